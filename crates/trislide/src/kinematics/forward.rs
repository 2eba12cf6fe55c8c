//! Forward kinematics by the paper's Newton method (SPEC.md "Forward kinematics"; paper eqs.
//! 14-23).

use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::Placement;
use crate::kinematics::jacobian::{condition_number, jacobian_from_axes};
use crate::math::{Real, Vector3, Vector6, rotation_from_vector};
use crate::pose::{JointVector, Pose};

/// Residual (metres) below which a step may reuse the previous Jacobian's factorisation.
const CHORD_RESIDUAL: Real = 1e-6;

type Lu6 = nalgebra::linalg::LU<Real, nalgebra::Const<6>, nalgebra::Const<6>>;

/// What one Newton step needs of a placement: its joint vector and the Jacobian's axes
/// (the lean part of [`crate::legs_at`]).
struct ConstraintState {
    joints: Vector6,
    arms: [Vector3; 3],
    slideways: [Vector3; 3],
    axes: [Vector3; 3],
}

#[inline]
fn constraint_state(platform: &Platform, placement: &Placement) -> ConstraintState {
    let mut state = ConstraintState {
        joints: Vector6::zeros(),
        arms: [Vector3::zeros(); 3],
        slideways: [Vector3::zeros(); 3],
        axes: [Vector3::zeros(); 3],
    };
    for (i, s) in platform.slideways().iter().enumerate() {
        let arm = placement.rotation * platform.platform_joints()[i];
        let from_start = placement.origin + arm - s.start;
        let slide = from_start.dot(&s.direction);
        let leg = from_start - s.direction * slide;
        let length = leg.norm();
        state.joints[i] = slide;
        state.joints[3 + i] = length;
        state.arms[i] = arm;
        state.slideways[i] = s.direction;
        state.axes[i] = if length > 0.0 {
            leg / length
        } else {
            s.upright
        };
    }
    state
}

/// Settings of the Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkOptions {
    /// Most Newton steps before [`Error::NotConverged`].
    pub max_iterations: usize,
    /// Converged when every joint value of the pose found is within this of the target,
    /// metres. (When rounding stops the residual from falling further, a residual below
    /// [`FkOptions::roundoff_floor`] that no longer halves per step is accepted too.)
    pub tolerance: Real,
    /// The largest residual (metres) accepted as converged when it stagnates at rounding level.
    pub roundoff_floor: Real,
}

impl Default for FkOptions {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            tolerance: 1e-14,
            roundoff_floor: 1e-10,
        }
    }
}

/// A converged forward-kinematics solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardKinematics {
    /// The home-relative pose, metres and radians.
    pub pose: Pose,
    /// The platform frame's placement in `{B}`.
    pub placement: Placement,
    /// Newton steps taken.
    pub iterations: usize,
    /// Largest joint error `max |q(pose)_k - q_k|` at the solution, metres.
    pub residual: Real,
}

/// Forward kinematics from the home pose as the first guess.
///
/// # Errors
/// As [`forward_kinematics`].
///
/// # Example
/// ```
/// use trislide::{Platform, Pose, forward_kinematics_from_home, joint_vector};
/// let machine = Platform::paper_optimum();
/// let pose = Pose::from_mm_deg([20.0, -10.0, 30.0, 5.0, -3.0, 10.0]);
/// let q = joint_vector(&machine, &pose).unwrap();
/// let fk = forward_kinematics_from_home(&machine, &q).unwrap();
/// assert!((fk.pose.x - pose.x).abs() < 1e-12);
/// assert!((fk.pose.yaw - pose.yaw).abs() < 1e-12);
/// ```
pub fn forward_kinematics_from_home(
    platform: &Platform,
    joints: &JointVector,
) -> Result<ForwardKinematics> {
    forward_kinematics(platform, joints, &Pose::HOME)
}

/// Forward kinematics: the pose whose joint vector is `joints`, by Newton's method from
/// `guess` with default [`FkOptions`].
///
/// # Errors
/// As [`forward_kinematics_with`].
pub fn forward_kinematics(
    platform: &Platform,
    joints: &JointVector,
    guess: &Pose,
) -> Result<ForwardKinematics> {
    forward_kinematics_with(platform, joints, guess, &FkOptions::default())
}

/// Forward kinematics by Newton's method on the six constraints of paper eqs. 14-15.
///
/// The constraints are written `q(X) - q = 0`, where `q(X)` is the closed-form inverse
/// kinematics of the placement `X = (T, R)`; their derivative is the Jacobian `J` of
/// [`crate::jacobian()`] (paper eq. 21 up to row scaling). Each step solves `J ΔX = -(q(X) - q)`
/// (eq. 23) and updates `T ← T + Δv` and `R ← exp([Δω]×) R`: the orientation moves on the
/// rotation group, never by adding to Euler angles. Once the residual is below 1 µm, steps
/// reuse the last factorisation of `J` (the chord method) while each still cuts the residual
/// at least fourfold; otherwise `J` is rebuilt, so convergence stays quadratic where it
/// matters and the answer is as exact as a full Newton iteration's.
///
/// # Errors
/// - [`Error::InvalidInput`] when the joint vector or guess is not finite.
/// - [`Error::Singular`] when the Jacobian at an iterate is singular (its condition number is
///   given).
/// - [`Error::NotConverged`] when the iteration runs out of steps or diverges, with the
///   steps taken and the residual left.
pub fn forward_kinematics_with(
    platform: &Platform,
    joints: &JointVector,
    guess: &Pose,
    options: &FkOptions,
) -> Result<ForwardKinematics> {
    joints.ensure_finite("joints")?;
    guess.ensure_finite("guess")?;
    // The readings less their offsets: the geometric joint values the constraints match.
    let target = joints.to_vector() - platform.reading_offsets().to_vector();
    let mut placement = Placement::from_pose(guess, platform.home_height());
    let mut previous = Real::INFINITY;
    let mut iterations = 0;
    let mut factor: Option<Lu6> = None;
    let mut fresh_jacobian = true;
    loop {
        let state = constraint_state(platform, &placement);
        let error = state.joints - target;
        let residual = error.amax();
        // Rounding stops the fall only after a full Newton step: a chord step that fails to
        // contract is followed by a full one instead.
        let stagnated =
            fresh_jacobian && residual <= options.roundoff_floor && residual > 0.5 * previous;
        if residual <= options.tolerance || stagnated {
            return Ok(ForwardKinematics {
                pose: placement.to_pose(platform.home_height()),
                placement,
                iterations,
                residual,
            });
        }
        if iterations >= options.max_iterations || !residual.is_finite() || residual > 1e3 {
            return Err(Error::NotConverged {
                iterations,
                residual,
            });
        }
        // Near the solution the Jacobian barely changes: reuse its factorisation (the chord
        // method) while each step still cuts the residual by 4 or more.
        let reuse = residual <= CHORD_RESIDUAL && residual <= 0.25 * previous;
        fresh_jacobian = !reuse || factor.is_none();
        if fresh_jacobian {
            let j = jacobian_from_axes(&state.arms, &state.slideways, &state.axes);
            let lu = j.lu();
            let diag = lu.u().diagonal().abs();
            if diag.min().is_nan() || diag.min() <= 1e-13 * diag.max() {
                return Err(Error::Singular {
                    condition: condition_number(&j),
                });
            }
            factor = Some(lu);
        }
        let step = factor
            .as_ref()
            .and_then(|lu| lu.solve(&(-error)))
            .ok_or(Error::Singular {
                condition: Real::INFINITY,
            })?;
        placement.origin += Vector3::new(step[0], step[1], step[2]);
        placement.rotation =
            rotation_from_vector(&Vector3::new(step[3], step[4], step[5])) * placement.rotation;
        previous = residual;
        iterations += 1;
    }
}
