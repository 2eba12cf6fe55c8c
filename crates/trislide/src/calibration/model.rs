//! The identification problem: the parameter vector, the readings and target positions it
//! predicts, its residuals and their Jacobian.
//!
//! Every parameter is a value added to a base value (`base[k] + x[k]`), so `x = 0` is the
//! nominal machine (and the first estimates of the frame and the targets). The vector holds,
//! in order: per leg the slideway's start moved along, up and sideways of its nominal
//! direction (m), the direction turned about the nominal upright and side axes (rad), the
//! carriage's and the leg's reading offsets (m); then the spherical joints (pose mode: each
//! joint's x, y, z in `{P}`; target mode: the joint circle's radius and the angles of joints 2
//! and 3 on it, joint 1 on the x axis of `{P}`); then, with a free measurement frame, its
//! translation (m) and a rotation vector (rad) applied before its first estimate; then, in
//! target mode, each target's position in `{P}`.
//!
//! In target mode each pose of the platform is unknown too: for given parameters each pose is
//! fitted to its own rows (its six readings and its targets) by Gauss-Newton, and the
//! Jacobian of the parameters is projected off the poses' columns (variable projection,
//! Kaufman's form), so the outer solver sees a function of the parameters alone.

use nalgebra::{DMatrix, DVector};

use crate::geometry::Platform;
use crate::kinematics::inverse::Placement;
use crate::math::{Matrix3, Real, Vector3, rotation_from_vector};
use crate::pose::Pose;

/// Parameters per leg: the slideway's five and the two reading offsets.
pub(super) const PER_LEG: usize = 7;
/// Names of a leg's parameters (with `{i}` the leg number).
const LEG_PARAMETERS: [&str; PER_LEG] = [
    "slideway{i}_start_along",
    "slideway{i}_start_up",
    "slideway{i}_start_side",
    "slideway{i}_turn_up",
    "slideway{i}_turn_side",
    "carriage{i}_offset",
    "leg{i}_offset",
];
/// Names of the measurement frame's parameters.
const FRAME_PARAMETERS: [&str; 6] = [
    "frame_x",
    "frame_y",
    "frame_z",
    "frame_turn_x",
    "frame_turn_y",
    "frame_turn_z",
];
/// Step of the central differences, in parameter units (m, rad).
const STEP: Real = 1e-7;

/// A rigid transform `p_B = rotation · p_M + translation` from the measurement frame `{M}` to
/// the base frame `{B}` (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTransform {
    /// Rotation from `{M}` to `{B}`.
    pub rotation: Matrix3,
    /// Origin of `{M}` in `{B}`, metres.
    pub translation: Vector3,
}

impl FrameTransform {
    /// The identity: the measurements are in `{B}`.
    pub const IDENTITY: Self = Self {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A point given in `{M}`, in `{B}`.
    #[must_use]
    pub fn apply(&self, p: &Vector3) -> Vector3 {
        self.rotation * p + self.translation
    }
}

/// One leg of the model: its slideway, its joint in `{P}`, its reading offsets.
#[derive(Debug, Clone, Copy)]
pub(super) struct Leg {
    pub start: Vector3,
    pub direction: Vector3,
    pub joint: Vector3,
    pub carriage_offset: Real,
    pub leg_offset: Real,
}

/// Everything the parameters `x` describe.
pub(super) struct State {
    pub legs: [Leg; 3],
    pub frame: FrameTransform,
    pub targets: Vec<Vector3>,
}

impl State {
    /// The six readings the model predicts at `placement`.
    fn readings(&self, placement: &Placement, out: &mut [Real]) {
        for (i, leg) in self.legs.iter().enumerate() {
            let joint = placement.origin + placement.rotation * leg.joint;
            let rel = joint - leg.start;
            let d = rel.dot(&leg.direction);
            out[i] = d + leg.carriage_offset;
            out[3 + i] = (rel - leg.direction * d).norm() + leg.leg_offset;
        }
    }
}

/// One target row: which target, where it was measured (in `{M}`), the input row it came from.
#[derive(Debug, Clone, Copy)]
pub(super) struct TargetRow {
    pub target: usize,
    pub position: Vector3,
}

/// The rows of one pose of the platform.
#[derive(Debug, Clone)]
pub(super) enum Group {
    /// A measured pose (home-relative in `{B}`, or with a free frame the placement in `{M}`).
    Pose { readings: [Real; 6], pose: Pose },
    /// Targets measured at an unknown pose.
    Targets {
        readings: [Real; 6],
        rows: Vec<TargetRow>,
    },
}

impl Group {
    pub fn readings(&self) -> &[Real; 6] {
        match self {
            Self::Pose { readings, .. } | Self::Targets { readings, .. } => readings,
        }
    }

    /// Input rows of this group.
    pub fn input_rows(&self) -> usize {
        match self {
            Self::Pose { .. } => 1,
            Self::Targets { rows, .. } => rows.len(),
        }
    }

    /// Residual rows of this group.
    pub fn len(&self) -> usize {
        match self {
            Self::Pose { .. } => 6,
            Self::Targets { rows, .. } => 6 + 3 * rows.len(),
        }
    }
}

/// How the spherical joints are parametrised.
#[derive(Debug, Clone, Copy)]
pub(super) enum Joints {
    /// Each joint's x, y, z in `{P}`, from the nominal ones.
    Free([Vector3; 3]),
    /// On a circle in the plane z = 0 of `{P}` centred on its origin, joint 1 on its x axis:
    /// the radius and the angles of joints 2 and 3.
    Circle {
        radius: Real,
        angle2: Real,
        angle3: Real,
    },
}

impl Joints {
    fn count(&self) -> usize {
        match self {
            Self::Free(_) => 9,
            Self::Circle { .. } => 3,
        }
    }
}

/// The problem: the nominal machine's frames, the parametrisation and the measurements.
#[derive(Clone)]
pub(super) struct Problem {
    start: [Vector3; 3],
    along: [Vector3; 3],
    up: [Vector3; 3],
    side: [Vector3; 3],
    offsets: [Real; 6],
    pub home_height: Real,
    pub joints: Joints,
    /// The first estimate of the measurement frame; `None`: the measurements are in `{B}`.
    pub frame: Option<FrameTransform>,
    /// Target names, in order of first appearance.
    pub target_names: Vec<String>,
    /// First estimates of the targets in `{P}`, metres.
    pub target_start: Vec<Vector3>,
    pub groups: Vec<Group>,
}

impl Problem {
    pub fn new(platform: &Platform, joints: Joints, groups: Vec<Group>) -> Self {
        let s = platform.slideways();
        Self {
            start: std::array::from_fn(|i| s[i].start),
            along: std::array::from_fn(|i| s[i].direction),
            up: std::array::from_fn(|i| s[i].upright),
            side: std::array::from_fn(|i| s[i].tilt_reference),
            offsets: platform.reading_offsets().to_array(),
            home_height: platform.home_height(),
            joints,
            frame: None,
            target_names: Vec::new(),
            target_start: Vec::new(),
            groups,
        }
    }

    pub fn is_target_mode(&self) -> bool {
        matches!(self.joints, Joints::Circle { .. })
    }

    fn joints_at(&self) -> usize {
        3 * PER_LEG
    }

    pub fn frame_at(&self) -> Option<usize> {
        self.frame.map(|_| self.joints_at() + self.joints.count())
    }

    pub fn targets_at(&self) -> usize {
        self.joints_at() + self.joints.count() + if self.frame.is_some() { 6 } else { 0 }
    }

    /// The parameters that are first estimates (the frame's and the targets'), not the
    /// nominal machine's.
    pub fn first_estimates(&self) -> Vec<usize> {
        (self.frame_at().unwrap_or(self.targets_at())..self.len()).collect()
    }

    /// Parameters in all.
    pub fn len(&self) -> usize {
        self.targets_at() + 3 * self.target_names.len()
    }

    /// Residual rows in all.
    pub fn rows(&self) -> usize {
        self.groups.iter().map(Group::len).sum()
    }

    /// Each parameter's name and base value (the nominal machine's, or the first estimate).
    pub fn names_and_bases(&self) -> Vec<(String, Real)> {
        let mut out = Vec::with_capacity(self.len());
        for i in 0..3 {
            for (p, name) in LEG_PARAMETERS.iter().enumerate() {
                let base = match p {
                    5 => self.offsets[i],
                    6 => self.offsets[3 + i],
                    _ => 0.0,
                };
                out.push((name.replace("{i}", &(i + 1).to_string()), base));
            }
        }
        match self.joints {
            Joints::Free(joints) => {
                for (i, joint) in joints.iter().enumerate() {
                    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
                        out.push((format!("joint{}_{axis}", i + 1), joint[a]));
                    }
                }
            }
            Joints::Circle {
                radius,
                angle2,
                angle3,
            } => {
                out.push(("joint_circle_radius".to_owned(), radius));
                out.push(("joint2_angle".to_owned(), angle2));
                out.push(("joint3_angle".to_owned(), angle3));
            }
        }
        if let Some(frame) = self.frame {
            for (a, name) in FRAME_PARAMETERS.iter().enumerate() {
                let base = if a < 3 { frame.translation[a] } else { 0.0 };
                out.push(((*name).to_owned(), base));
            }
        }
        for (name, start) in self.target_names.iter().zip(&self.target_start) {
            for (a, axis) in ["x", "y", "z"].iter().enumerate() {
                out.push((format!("target_{name}_{axis}"), start[a]));
            }
        }
        out
    }

    /// What the parameters `x` describe.
    pub fn state(&self, x: &[Real]) -> State {
        let joint = |i: usize| -> Vector3 {
            let j = &x[self.joints_at()..];
            match self.joints {
                Joints::Free(nominal) => {
                    nominal[i] + Vector3::new(j[3 * i], j[3 * i + 1], j[3 * i + 2])
                }
                Joints::Circle {
                    radius,
                    angle2,
                    angle3,
                } => {
                    let r = radius + j[0];
                    let angle = match i {
                        0 => 0.0,
                        1 => angle2 + j[1],
                        _ => angle3 + j[2],
                    };
                    Vector3::new(r * angle.cos(), r * angle.sin(), 0.0)
                }
            }
        };
        let legs = std::array::from_fn(|i| {
            let p = &x[PER_LEG * i..PER_LEG * (i + 1)];
            Leg {
                start: self.start[i]
                    + self.along[i] * p[0]
                    + self.up[i] * p[1]
                    + self.side[i] * p[2],
                direction: (self.along[i] + self.side[i] * p[3] - self.up[i] * p[4]).normalize(),
                joint: joint(i),
                carriage_offset: self.offsets[i] + p[5],
                leg_offset: self.offsets[3 + i] + p[6],
            }
        });
        let frame = match (self.frame, self.frame_at()) {
            (Some(start), Some(at)) => {
                let f = &x[at..at + 6];
                FrameTransform {
                    rotation: rotation_from_vector(&Vector3::new(f[3], f[4], f[5]))
                        * start.rotation,
                    translation: start.translation + Vector3::new(f[0], f[1], f[2]),
                }
            }
            _ => FrameTransform::IDENTITY,
        };
        let at = self.targets_at();
        let targets = self
            .target_start
            .iter()
            .enumerate()
            .map(|(k, t)| t + Vector3::new(x[at + 3 * k], x[at + 3 * k + 1], x[at + 3 * k + 2]))
            .collect();
        State {
            legs,
            frame,
            targets,
        }
    }

    /// The placement of a measured pose in `{B}` through the frame.
    pub fn measured_placement(&self, frame: &FrameTransform, pose: &Pose) -> Placement {
        if self.frame.is_some() {
            Placement {
                origin: frame.apply(&Vector3::new(pose.x, pose.y, pose.z)),
                rotation: frame.rotation * pose.rotation(),
            }
        } else {
            Placement::from_pose(pose, self.home_height)
        }
    }

    /// Group `g`'s residuals at `state`, with `pose` the platform's pose in target mode.
    pub fn group_residuals(&self, s: &State, g: usize, pose: &Pose, out: &mut [Real]) {
        let group = &self.groups[g];
        let placement = match group {
            Group::Pose { pose, .. } => self.measured_placement(&s.frame, pose),
            Group::Targets { .. } => Placement::from_pose(pose, self.home_height),
        };
        s.readings(&placement, &mut out[..6]);
        for (r, read) in out[..6].iter_mut().zip(group.readings()) {
            *r -= read;
        }
        if let Group::Targets { rows, .. } = group {
            for (k, row) in rows.iter().enumerate() {
                // In {M}, where the noise is, and unchanged when the base and the frame
                // move together.
                let e = s.frame.rotation.transpose()
                    * (placement.origin + placement.rotation * s.targets[row.target]
                        - s.frame.translation)
                    - row.position;
                out[6 + 3 * k..9 + 3 * k].copy_from_slice(e.as_slice());
            }
        }
    }

    /// Group `g`'s Jacobian with respect to its pose (rows × 6), by central differences.
    fn pose_jacobian(&self, s: &State, g: usize, pose: &Pose) -> DMatrix<Real> {
        let rows = self.groups[g].len();
        let mut j = DMatrix::zeros(rows, 6);
        let (mut plus, mut minus) = (vec![0.0; rows], vec![0.0; rows]);
        let v = pose.to_array();
        for c in 0..6 {
            let mut p = v;
            p[c] = v[c] + STEP;
            self.group_residuals(s, g, &Pose::from_array(p), &mut plus);
            p[c] = v[c] - STEP;
            self.group_residuals(s, g, &Pose::from_array(p), &mut minus);
            for r in 0..rows {
                j[(r, c)] = (plus[r] - minus[r]) / (2.0 * STEP);
            }
        }
        j
    }

    /// Fits the pose of target group `g` to its rows at `state` (Gauss-Newton from `pose`).
    pub fn fit_pose(&self, s: &State, g: usize, pose: &mut Pose) {
        let rows = self.groups[g].len();
        let mut r = vec![0.0; rows];
        for _ in 0..12 {
            self.group_residuals(s, g, pose, &mut r);
            let j = self.pose_jacobian(s, g, pose);
            let rhs = -(j.transpose() * DVector::from_column_slice(&r));
            let Some(step) = (j.transpose() * &j).cholesky().map(|c| c.solve(&rhs)) else {
                return;
            };
            let mut v = pose.to_array();
            for (a, d) in v.iter_mut().zip(step.iter()) {
                *a += d;
            }
            *pose = Pose::from_array(v);
            if step.norm() < 1e-11 {
                return;
            }
        }
    }

    /// Every residual at `x` (metres); in target mode the poses are fitted first, starting
    /// from `poses`.
    pub fn residuals(&self, x: &[Real], poses: &mut [Pose]) -> Vec<Real> {
        let s = self.state(x);
        let mut r = vec![0.0; self.rows()];
        let mut at = 0;
        for (g, pose) in poses.iter_mut().enumerate() {
            let len = self.groups[g].len();
            if self.is_target_mode() {
                self.fit_pose(&s, g, pose);
            }
            self.group_residuals(&s, g, pose, &mut r[at..at + len]);
            at += len;
        }
        r
    }

    /// Columns `active` of the Jacobian of the residuals at `x` and the fitted `poses`, by
    /// central differences; in target mode each group's block projected off its pose's
    /// columns.
    pub fn jacobian(&self, x: &[Real], poses: &[Pose], active: &[usize]) -> DMatrix<Real> {
        let rows = self.rows();
        let mut j = DMatrix::zeros(rows, active.len());
        let mut probe = x.to_vec();
        let mut plus = vec![0.0; rows];
        let mut minus = vec![0.0; rows];
        let fill = |state: &State, out: &mut [Real]| {
            let mut at = 0;
            for (g, pose) in poses.iter().enumerate() {
                let len = self.groups[g].len();
                self.group_residuals(state, g, pose, &mut out[at..at + len]);
                at += len;
            }
        };
        for (c, &k) in active.iter().enumerate() {
            probe[k] = x[k] + STEP;
            fill(&self.state(&probe), &mut plus);
            probe[k] = x[k] - STEP;
            fill(&self.state(&probe), &mut minus);
            probe[k] = x[k];
            for r in 0..rows {
                j[(r, c)] = (plus[r] - minus[r]) / (2.0 * STEP);
            }
        }
        if self.is_target_mode() {
            let s = self.state(x);
            let mut at = 0;
            for (g, pose) in poses.iter().enumerate() {
                let len = self.groups[g].len();
                let jp = self.pose_jacobian(&s, g, pose);
                if let Some(c) = (jp.transpose() * &jp).cholesky() {
                    let block = j.rows(at, len).clone_owned();
                    let projected = &block - &jp * c.solve(&(jp.transpose() * &block));
                    j.rows_mut(at, len).copy_from(&projected);
                }
                at += len;
            }
        }
        j
    }
}

/// The rigid transform `(R, t)` that best maps the points `from` onto `to` in the least-squares
/// sense (Kabsch: the SVD of the cross-covariance, a reflection turned into a rotation).
pub(super) fn best_fit(from: &[Vector3], to: &[Vector3]) -> FrameTransform {
    let n = from.len().max(1) as Real;
    let cf = from.iter().sum::<Vector3>() / n;
    let ct = to.iter().sum::<Vector3>() / n;
    let h: Matrix3 = from
        .iter()
        .zip(to)
        .map(|(f, t)| (t - ct) * (f - cf).transpose())
        .sum();
    let svd = h.svd(true, true);
    let rotation = match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => {
            let mut d = Matrix3::identity();
            d[(2, 2)] = (u * v_t).determinant().signum();
            u * d * v_t
        }
        _ => Matrix3::identity(),
    };
    FrameTransform {
        rotation,
        translation: ct - rotation * cf,
    }
}

/// The frame of three joint centres as SPEC.md defines `{P}`: origin at the centre of their
/// circle, z normal to their plane and upwards (towards +z of the frame they are given in), x
/// towards joint 1. Returns the frame's rotation (columns: its axes), its origin, and the
/// circle's radius and the angles of joints 2 and 3.
pub(super) fn joint_circle(p: &[Vector3; 3]) -> (Matrix3, Vector3, Real, Real, Real) {
    let (a, b) = (p[1] - p[0], p[2] - p[0]);
    let mut normal = a.cross(&b);
    if normal.z < 0.0 {
        normal = -normal;
    }
    // Circumcentre of the triangle.
    let centre = p[0]
        + (b * a.norm_squared() - a * b.norm_squared()).cross(&a.cross(&b))
            / (2.0 * a.cross(&b).norm_squared());
    let z = normal.normalize();
    let x = (p[0] - centre).normalize();
    let y = z.cross(&x);
    let axes = Matrix3::from_columns(&[x, y, z]);
    let local = |q: &Vector3| axes.transpose() * (q - centre);
    let angle = |q: &Vector3| {
        let l = local(q);
        l.y.atan2(l.x)
    };
    (
        axes,
        centre,
        (p[0] - centre).norm(),
        angle(&p[1]),
        angle(&p[2]),
    )
}
