//! Singularity analysis of a pose: how far the Jacobian is from losing
//! rank, of which kind, and in which direction the platform would move uncontrolled.
//!
//! With `q̇ = J (v, ω)` (see [`crate::jacobian()`]) two things can go wrong:
//! - a **serial** (type I) singularity, where a leg's own chain (carriage P, revolute R, leg
//!   P) loses a degree of freedom: the joint point moves at `ḋ u + l̇ w + l θ̇ (u × w)`, whose
//!   three directions are independent unless the leg length `l` is zero;
//! - a **parallel** (type II) singularity, where `J` itself loses rank: some twist `(v, ω)`
//!   needs no joint rate at all, so the locked actuators no longer hold the platform and it
//!   can move along that twist.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::inverse_kinematics;
use crate::kinematics::jacobian::{Twist, jacobian};
use crate::math::{Real, Vector3};
use crate::pose::Pose;

/// Inverse condition number below which a pose is called singular.
pub const SINGULAR_INVERSE_CONDITION: Real = 1e-9;

/// Inverse condition number below which a pose is called near-singular.
pub const NEAR_SINGULAR_INVERSE_CONDITION: Real = 1e-3;

/// The kind of singularity at a pose.
#[derive(Debug, Clone, PartialEq)]
pub enum SingularityKind {
    /// Neither kind: the platform is fully controlled here.
    Regular,
    /// Close to a parallel singularity (inverse condition below
    /// [`NEAR_SINGULAR_INVERSE_CONDITION`]).
    NearParallel,
    /// A parallel (type II) singularity: `J` has lost rank.
    Parallel,
    /// A serial (type I) singularity: these legs (1-based) have zero length.
    Serial(Vec<usize>),
}

/// What [`singularity`] finds at a pose.
#[derive(Debug, Clone, PartialEq)]
pub struct SingularityReport {
    /// `det J` (SI units).
    pub determinant: Real,
    /// Condition number of `J` with its angular columns divided by `r_p` (no units).
    pub condition: Real,
    /// Its inverse: the distance to a parallel singularity, 1 isotropic, 0 singular.
    pub inverse_condition: Real,
    /// The smallest singular value of the scaled `J`.
    pub smallest_singular_value: Real,
    /// The kind of singularity.
    pub kind: SingularityKind,
    /// The platform twist (unit length, with `ω` scaled by `r_p`) that needs the least joint
    /// motion: at a parallel singularity, the uncontrolled motion. Linear part m/s, angular
    /// part rad/s, in `{B}`.
    pub weakest_motion: Twist,
    /// The joint rates (m/s) that `weakest_motion` needs: `J · twist`; zero at a parallel
    /// singularity.
    pub weakest_rates: [Real; 6],
    /// `weakest_motion` as a screw: the line the platform would turn about and slide along.
    pub weakest_screw: ScrewMotion,
    /// How many independent uncontrolled motions there are: the singular values of the scaled
    /// `J` below [`SINGULAR_INVERSE_CONDITION`] times the largest (0 off a parallel
    /// singularity; 3 with the platform flat in the slideways' plane, where heave, roll and
    /// pitch are all free).
    pub nullity: usize,
}

/// A platform twist seen as a screw motion (Chasles): a rotation about a line in `{B}` with
/// a translation along it, or a pure translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScrewMotion {
    /// No rotation (`|ω| r_p` below 1e-9 of `|v|`): a translation along `direction` (unit).
    Translation {
        /// Unit direction in `{B}`.
        direction: Vector3,
    },
    /// A rotation about `axis` (unit, `{B}`) through `point` (the point of the axis nearest
    /// the platform origin, metres in `{B}`) with `pitch` metres of travel along the axis per
    /// radian.
    Screw {
        /// Unit axis direction in `{B}`.
        axis: Vector3,
        /// The axis' point nearest the platform origin `T`, metres in `{B}`.
        point: Vector3,
        /// Translation along the axis per radian of rotation, metres.
        pitch: Real,
    },
}

impl ScrewMotion {
    /// The screw of a twist `(v, ω)`, with `v` the velocity of the platform origin `origin`
    /// (metres in `{B}`) and `r` the length that makes rotation and translation comparable.
    #[must_use]
    pub fn of_twist(twist: &Twist, origin: &Vector3, r: Real) -> Self {
        let (v, w) = (twist.linear, twist.angular);
        let w2 = w.norm_squared();
        if w.norm() * r <= 1e-9 * v.norm() || w2 == 0.0 {
            return Self::Translation {
                direction: v.try_normalize(0.0).unwrap_or_else(Vector3::zeros),
            };
        }
        Self::Screw {
            axis: w / w2.sqrt(),
            // v = v_axis + ω × (T - p): the axis point nearest T is T + ω × v / |ω|².
            point: origin + w.cross(&v) / w2,
            pitch: w.dot(&v) / w2,
        }
    }
}

/// The singularity analysis of a pose.
///
/// # Errors
/// [`crate::Error::InvalidInput`] for a non-finite pose or overflowing joint values.
pub fn singularity(platform: &Platform, pose: &Pose) -> Result<SingularityReport> {
    let ik = inverse_kinematics(platform, pose)?;
    let j = jacobian(platform, pose)?;
    let r = platform.platform_radius();
    let scaled = crate::kinematics::jacobian::scaled_jacobian(platform, &j);
    let svd = scaled.svd(false, true);
    let (mut k_min, mut s_min, mut s_max) = (0, Real::INFINITY, 0.0);
    for (k, &s) in svd.singular_values.iter().enumerate() {
        if s < s_min {
            (k_min, s_min) = (k, s);
        }
        s_max = Real::max(s_max, s);
    }
    let inverse_condition = if s_max > 0.0 { s_min / s_max } else { 0.0 };
    let condition = if s_min > 0.0 {
        s_max / s_min
    } else {
        Real::INFINITY
    };
    let direction = svd
        .v_t
        .map(|v_t| v_t.row(k_min).transpose())
        .unwrap_or_default();
    // Back from the scaled coordinates: ω = ω_scaled / r, then to unit length.
    let linear = Vector3::new(direction[0], direction[1], direction[2]);
    let angular = Vector3::new(direction[3], direction[4], direction[5]) / r;
    let norm = (linear.norm_squared() + (angular * r).norm_squared())
        .sqrt()
        .max(1e-300);
    let weakest_motion = Twist {
        linear: linear / norm,
        angular: angular / norm,
    };
    let rates = j * weakest_motion.to_vector();
    let nullity = svd
        .singular_values
        .iter()
        .filter(|&&v| v <= SINGULAR_INVERSE_CONDITION * s_max)
        .count();
    let origin = pose.origin(platform.home_height());
    let weakest_screw = ScrewMotion::of_twist(&weakest_motion, &origin, r);
    let short: Vec<usize> = ik
        .legs
        .iter()
        .enumerate()
        .filter(|(_, l)| l.length < 1e-9)
        .map(|(i, _)| i + 1)
        .collect();
    let kind = if !short.is_empty() {
        SingularityKind::Serial(short)
    } else if inverse_condition < SINGULAR_INVERSE_CONDITION {
        SingularityKind::Parallel
    } else if inverse_condition < NEAR_SINGULAR_INVERSE_CONDITION {
        SingularityKind::NearParallel
    } else {
        SingularityKind::Regular
    };
    Ok(SingularityReport {
        determinant: j.determinant(),
        condition,
        inverse_condition,
        smallest_singular_value: s_min,
        kind,
        weakest_motion,
        weakest_rates: [rates[0], rates[1], rates[2], rates[3], rates[4], rates[5]],
        weakest_screw,
        nullity,
    })
}

/// A plane of poses for [`singularity_map`]: two pose axes varied, the rest fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    /// x and y vary; z fixed.
    XY,
    /// x and z vary; y fixed.
    XZ,
    /// y and z vary; x fixed.
    YZ,
}

/// A rectangular grid of poses in a [`Plane`] (home-relative, metres and radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slice {
    /// Which two position axes vary.
    pub plane: Plane,
    /// The value of the third position axis, metres.
    pub at: Real,
    /// Roll, pitch, yaw of every pose, radians.
    pub orientation: [Real; 3],
    /// Range of the first varying axis, metres.
    pub first: [Real; 2],
    /// Range of the second varying axis, metres.
    pub second: [Real; 2],
    /// Grid spacing, metres.
    pub step: Real,
}

impl Slice {
    /// The grid's poses, row by row (second axis outer, first inner).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-finite value, an empty range, a non-positive step, or
    /// more than 4 million points.
    pub fn poses(&self) -> Result<Vec<Pose>> {
        let bad = |reason: String| Error::InvalidInput {
            what: "slice".into(),
            reason,
        };
        let values = [
            self.at,
            self.first[0],
            self.first[1],
            self.second[0],
            self.second[1],
            self.step,
        ];
        if values
            .iter()
            .chain(&self.orientation)
            .any(|v| !v.is_finite())
        {
            return Err(bad("a value is not a finite number".into()));
        }
        if self.step <= 0.0 || self.first[1] < self.first[0] || self.second[1] < self.second[0] {
            return Err(bad(
                "the step must be positive and each range from low to high".into(),
            ));
        }
        let count = |r: [Real; 2]| ((r[1] - r[0]) / self.step + 1e-9).floor() as usize + 1;
        let (n1, n2) = (count(self.first), count(self.second));
        if n1.saturating_mul(n2) > 4_000_000 {
            return Err(bad(format!(
                "{n1} × {n2} points is too many (at most 4 million): use a coarser step"
            )));
        }
        let [roll, pitch, yaw] = self.orientation;
        let mut poses = Vec::with_capacity(n1 * n2);
        for b in 0..n2 {
            let v = self.second[0] + b as Real * self.step;
            for a in 0..n1 {
                let u = self.first[0] + a as Real * self.step;
                let (x, y, z) = match self.plane {
                    Plane::XY => (u, v, self.at),
                    Plane::XZ => (u, self.at, v),
                    Plane::YZ => (self.at, u, v),
                };
                poses.push(Pose::new(x, y, z, roll, pitch, yaw));
            }
        }
        Ok(poses)
    }
}

/// One point of a [`singularity_map`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapSample {
    /// The pose.
    pub pose: Pose,
    /// Distance to a parallel singularity (as [`SingularityReport::inverse_condition`]).
    pub inverse_condition: Real,
    /// `det J`.
    pub determinant: Real,
    /// Whether the pose is reachable (joint ranges and the description's limits).
    pub reachable: bool,
}

/// The distance to a singularity over a slice of poses, reachable or not (singular loci often
/// lie outside the workspace, and a designer wants to see how far), on all cores.
///
/// # Errors
/// As [`Slice::poses`].
pub fn singularity_map(platform: &Platform, slice: &Slice) -> Result<Vec<MapSample>> {
    let poses = slice.poses()?;
    Ok(poses
        .par_iter()
        .filter_map(|pose| {
            let report = singularity(platform, pose).ok()?;
            Some(MapSample {
                pose: *pose,
                inverse_condition: report.inverse_condition,
                determinant: report.determinant,
                reachable: crate::kinematics::is_reachable(platform, pose),
            })
        })
        .collect())
}
