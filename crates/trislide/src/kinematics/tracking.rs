//! Forward kinematics along a trajectory: each sample is solved by
//! continuation from the previous one, so the platform stays on one assembly branch, and
//! every sample where that could fail says so instead of jumping silently.
//!
//! Three things are watched at each sample:
//! - **near a singularity**: the Jacobian's inverse condition number (1-norm, with the
//!   angular columns divided by `r_p`) falls below [`TrackOptions::near_singular`]. There two
//!   assembly modes come close, and which one the joints lead to is ambiguous; the distance to
//!   the nearest other mode is then computed from every assembly mode
//!   ([`crate::kinematics::assembly_modes::assembly_modes`]) and reported.
//! - **branch changed**: the sign of `det J` differs from the previous sample's: the solution
//!   crossed a parallel singularity or jumped to another branch.
//! - **jump**: the pose moved much further than the joints' change predicts to first order,
//!   `ΔX ≈ J⁻¹ Δq` at the previous pose (more than [`TrackOptions::jump_ratio`] times the
//!   predicted step away from the prediction).
//!
//! Each sample also says whether it is in the machine's own assembly mode (the one
//! connected to home, [`TrackedPose::other_mode`]). A first sample started from home is
//! solved by [`forward_kinematics_own_mode`], which retries by continuation from home a
//! solve that crossed a singularity and flags one it cannot bring back; one started from
//! another guess is in another mode when its `det J` has another sign than at home; a
//! continued sample keeps its predecessor's mode unless `det J` changed sign.

use crate::error::Result;
use crate::geometry::Platform;
use crate::kinematics::assembly_modes::assembly_modes;
use crate::kinematics::forward::{
    FkOptions, ForwardKinematics, forward_kinematics_own_mode, forward_kinematics_with,
};
use crate::kinematics::jacobian::{jacobian, scaled_jacobian};
use crate::math::{Matrix6, Real, Vector6};
use crate::pose::{JointVector, Pose};

/// Settings of a [`Tracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOptions {
    /// Newton's method settings for each sample.
    pub fk: FkOptions,
    /// Inverse condition number (1-norm, see [`inverse_condition_1`]) below which a sample is
    /// near a singularity. On the default machine it is 0.22 at home and stays above 0.15 at
    /// the single-axis extremes; 10 mm from the flat-platform singularity it is 0.014.
    pub near_singular: Real,
    /// A sample has jumped when its pose is further from the first-order prediction than this
    /// many times the predicted step (plus 1 µm).
    pub jump_ratio: Real,
}

impl Default for TrackOptions {
    fn default() -> Self {
        Self {
            fk: FkOptions::default(),
            near_singular: 2e-2,
            jump_ratio: 0.5,
        }
    }
}

/// Why a tracked sample may not be on the branch it came from.
#[derive(Debug, Clone, PartialEq)]
pub enum BranchWarning {
    /// Close to a parallel singularity, where branches meet.
    NearSingular {
        /// The inverse condition number at the sample (1-norm).
        inverse_condition: Real,
        /// Distance (the sum over the pose components of metres and radians, as
        /// [`crate::kinematics::assembly_modes::assembly_modes`] sorts by) from the tracked pose to the
        /// nearest other assembly mode; `None` when there is no other.
        nearest_other: Option<Real>,
    },
    /// `det J` changed sign since the previous sample.
    BranchChanged {
        /// The previous sample's sign.
        from: i8,
        /// This sample's sign.
        to: i8,
    },
    /// The pose moved further than the joints' change predicts.
    Jumped {
        /// How far the pose moved (m, with rotations times `r_p`).
        step: Real,
        /// How far the first-order prediction said it would (same units).
        predicted: Real,
    },
}

impl std::fmt::Display for BranchWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NearSingular {
                inverse_condition,
                nearest_other,
            } => {
                write!(
                    f,
                    "near a singularity (inverse condition {inverse_condition:.2e})"
                )?;
                if let Some(d) = nearest_other {
                    write!(
                        f,
                        ": another assembly mode is {:.3} (mm + mrad) away",
                        d * 1000.0
                    )?;
                }
                f.write_str("; the branch may change here")
            }
            Self::BranchChanged { from, to } => write!(
                f,
                "det J changed sign ({from:+} to {to:+}): the solution crossed a singularity or \
                 moved to another assembly branch"
            ),
            Self::Jumped { step, predicted } => write!(
                f,
                "the pose moved {:.3} mm where the joints predict {:.3} mm: it may have jumped \
                 to another assembly branch",
                step * 1000.0,
                predicted * 1000.0
            ),
        }
    }
}

/// One sample solved by a [`Tracker`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedPose {
    /// The forward-kinematics solution.
    pub fk: ForwardKinematics,
    /// Sign of `det J` at the pose (its branch).
    pub det_sign: i8,
    /// Inverse condition number (1-norm) at the pose.
    pub inverse_condition: Real,
    /// Whether the pose is in another assembly mode than the machine's own (the one
    /// connected to home; see the [module](self) documentation).
    pub other_mode: bool,
    /// What may have gone wrong; empty on a plain step.
    pub warnings: Vec<BranchWarning>,
}

/// The inverse of the scaled Jacobian from the inverse of `J`: `(J D)⁻¹ = D⁻¹ J⁻¹` with
/// `D = diag(1, 1, 1, 1/r_p, 1/r_p, 1/r_p)`.
fn unscaled_inverse(platform: &Platform, inverse: &Matrix6) -> Matrix6 {
    let r = platform.platform_radius();
    Matrix6::from_fn(|row, c| {
        if row < 3 {
            inverse[(row, c)]
        } else {
            inverse[(row, c)] * r
        }
    })
}

fn norm1(m: &Matrix6) -> Real {
    (0..6)
        .map(|c| m.column(c).iter().map(|v| v.abs()).sum::<Real>())
        .fold(0.0, Real::max)
}

fn inverse_condition_of(j: &Matrix6, inverse: &Matrix6) -> Real {
    let k = norm1(j) * norm1(inverse);
    if k.is_finite() && k > 0.0 {
        1.0 / k
    } else {
        0.0
    }
}

/// `1 / (‖J‖₁ ‖J⁻¹‖₁)` of a (scaled) Jacobian: 0 when singular, at most 1. A cheap stand-in
/// for the 2-norm inverse condition number, within a factor of 6 of it.
#[must_use]
pub fn inverse_condition_1(j: &Matrix6) -> Real {
    j.try_inverse()
        .map_or(0.0, |inverse| inverse_condition_of(j, &inverse))
}

fn pose_distance(a: &Pose, b: &Pose) -> Real {
    let (a, b) = (a.to_array(), b.to_array());
    (0..6).map(|k| (a[k] - b[k]).abs()).sum()
}

/// Follows one assembly branch through a sequence of joint vectors.
#[derive(Debug, Clone)]
pub struct Tracker<'a> {
    platform: &'a Platform,
    options: TrackOptions,
    start: Pose,
    previous: Option<Previous>,
}

#[derive(Debug, Clone)]
struct Previous {
    joints: JointVector,
    pose: Pose,
    det_sign: i8,
    other_mode: bool,
    /// `J⁻¹` at the previous pose, when regular.
    inverse: Option<Matrix6>,
}

impl<'a> Tracker<'a> {
    /// A tracker whose first sample starts Newton's method from `start`.
    #[must_use]
    pub fn new(platform: &'a Platform, start: Pose, options: TrackOptions) -> Self {
        Self {
            platform,
            options,
            start,
            previous: None,
        }
    }

    /// Forgets the previous sample: the next one starts from the start pose again (after a
    /// gap in the trajectory, say).
    pub fn restart(&mut self) {
        self.previous = None;
    }

    /// Solves the next sample by continuation from the previous one.
    ///
    /// # Errors
    /// As [`forward_kinematics_with`]; after an error the tracker goes on from the last
    /// sample it solved (call [`Tracker::restart`] to start afresh).
    pub fn step(&mut self, joints: &JointVector) -> Result<TrackedPose> {
        // A first sample from home: the machine's own mode, retried from home if need be.
        let own = match &self.previous {
            None if self.start == Pose::HOME => Some(forward_kinematics_own_mode(
                self.platform,
                joints,
                &self.options.fk,
            )?),
            _ => None,
        };
        let fk = match (&own, &self.previous) {
            (Some(own), _) => own.fk,
            (None, previous) => {
                let guess = previous.as_ref().map_or(self.start, |p| p.pose);
                forward_kinematics_with(self.platform, joints, &guess, &self.options.fk)?
            }
        };
        let j = jacobian(self.platform, &fk.pose)?;
        let lu = j.lu();
        let det_sign: i8 = if lu.determinant() >= 0.0 { 1 } else { -1 };
        let other_mode = match (&own, &self.previous) {
            (Some(own), _) => own.other_mode,
            (None, Some(previous)) => previous.other_mode || previous.det_sign != det_sign,
            (None, None) => det_sign != home_det_sign(self.platform)?,
        };
        let inverse = lu.try_inverse();
        let inverse_condition = inverse.as_ref().map_or(0.0, |inverse| {
            inverse_condition_of(
                &scaled_jacobian(self.platform, &j),
                &unscaled_inverse(self.platform, inverse),
            )
        });
        let mut warnings = Vec::new();
        if let Some(previous) = &self.previous {
            if previous.det_sign != det_sign {
                warnings.push(BranchWarning::BranchChanged {
                    from: previous.det_sign,
                    to: det_sign,
                });
            }
            if let Some(inverse) = &previous.inverse {
                let r = self.platform.platform_radius();
                let dq = joints.to_vector() - previous.joints.to_vector();
                let predicted: Vector6 = inverse * dq;
                let (a, b) = (previous.pose, fk.pose);
                // The actual step as a twist: translation, and the rotation vector of
                // R_b R_aᵀ (small), in {B}.
                let relative = b.rotation() * a.rotation().transpose();
                let angle = nalgebra::Rotation3::from_matrix_unchecked(relative).scaled_axis();
                let actual =
                    Vector6::new(b.x - a.x, b.y - a.y, b.z - a.z, angle.x, angle.y, angle.z);
                let size = |v: &Vector6| {
                    (v.fixed_rows::<3>(0).norm_squared()
                        + (v.fixed_rows::<3>(3) * r).norm_squared())
                    .sqrt()
                };
                let off = size(&(actual - predicted));
                let predicted_size = size(&predicted);
                if off > self.options.jump_ratio * predicted_size + 1e-6 {
                    warnings.push(BranchWarning::Jumped {
                        step: size(&actual),
                        predicted: predicted_size,
                    });
                }
            }
        }
        if inverse_condition < self.options.near_singular {
            let nearest_other = assembly_modes(self.platform, joints, &fk.pose)
                .ok()
                .and_then(|modes| {
                    modes
                        .iter()
                        .map(|m| pose_distance(&m.pose, &fk.pose))
                        .filter(|d| *d > 1e-7)
                        .min_by(Real::total_cmp)
                });
            warnings.push(BranchWarning::NearSingular {
                inverse_condition,
                nearest_other,
            });
        }
        self.previous = Some(Previous {
            joints: *joints,
            pose: fk.pose,
            det_sign,
            other_mode,
            inverse,
        });
        Ok(TrackedPose {
            fk,
            det_sign,
            inverse_condition,
            other_mode,
            warnings,
        })
    }
}

/// The sign of `det J` at home.
fn home_det_sign(platform: &Platform) -> Result<i8> {
    Ok(if jacobian(platform, &Pose::HOME)?.determinant() >= 0.0 {
        1
    } else {
        -1
    })
}
