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
    let placement = Placement::from_pose(guess, platform.home_height());
    newton(platform, &target, placement, options).map(|(fk, _)| fk)
}

/// What Newton's method met on its way: the signs of `det J` (at the first iterate, the
/// guess, and whether every later Jacobian it built had the same sign), the size of its first
/// step and how far the solution is from where that step led (both in metres, rotations
/// times the platform radius: the first step is the first-order prediction `J⁻¹ Δq`).
#[derive(Debug, Clone, Copy)]
struct Path {
    first: i8,
    constant: bool,
    last: i8,
    first_step: Real,
    correction: Real,
}

/// Newton's method from `placement` to the geometric joint values `target` (see
/// [`forward_kinematics_with`]), with the signs of `det J` it met on the way.
fn newton(
    platform: &Platform,
    target: &Vector6,
    mut placement: Placement,
    options: &FkOptions,
) -> Result<(ForwardKinematics, Path)> {
    let mut previous = Real::INFINITY;
    let mut iterations = 0;
    let mut factor: Option<Lu6> = None;
    let mut fresh_jacobian = true;
    let mut signs: Option<(i8, bool, i8)> = None;
    let start = placement;
    let mut predicted: Option<Placement> = None;
    loop {
        let state = constraint_state(platform, &placement);
        let error = state.joints - target;
        let residual = error.amax();
        // Rounding stops the fall only after a full Newton step: a chord step that fails to
        // contract is followed by a full one instead.
        let stagnated =
            fresh_jacobian && residual <= options.roundoff_floor && residual > 0.5 * previous;
        if residual <= options.tolerance || stagnated {
            let (first, constant, last) = signs.unwrap_or_else(|| {
                let sign = determinant_sign(
                    &jacobian_from_axes(&state.arms, &state.slideways, &state.axes).lu(),
                );
                (sign, true, sign)
            });
            let r_p = platform.platform_radius();
            let predicted = predicted.unwrap_or(start);
            let path = Path {
                first,
                constant,
                last,
                first_step: placement_distance(&start, &predicted, r_p),
                correction: placement_distance(&predicted, &placement, r_p),
            };
            return Ok((
                ForwardKinematics {
                    pose: placement.to_pose(platform.home_height()),
                    placement,
                    iterations,
                    residual,
                },
                path,
            ));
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
            let sign = determinant_sign(&lu);
            signs = Some(match signs {
                None => (sign, true, sign),
                Some((first, constant, _)) => (first, constant && sign == first, sign),
            });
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
        if iterations == 1 {
            predicted = Some(placement);
        }
    }
}

/// How far apart two placements are: the origins' distance plus the angle between the
/// rotations times `r_p` (metres).
fn placement_distance(a: &Placement, b: &Placement, r_p: Real) -> Real {
    let relative = b.rotation * a.rotation.transpose();
    let cos = ((relative.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    (b.origin - a.origin).norm() + r_p * cos.acos()
}

/// The sign of the determinant of a factorised matrix: `+1` or `-1`.
fn determinant_sign(lu: &Lu6) -> i8 {
    if lu.determinant() >= 0.0 { 1 } else { -1 }
}

/// A forward-kinematics solution and the assembly mode it is in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeSolution {
    /// The solution.
    pub fk: ForwardKinematics,
    /// Sign of `det J` at the solution (its side of the parallel singularity).
    pub det_sign: i8,
    /// Whether the solution is in another assembly mode than the machine's own (the one
    /// connected to home): `det J` has another sign than at home, or no path from home
    /// without a change of its sign was found.
    pub other_mode: bool,
    /// Whether the solve went by continuation from home (the direct solve crossed a
    /// singularity, ended in another mode or failed).
    pub continued: bool,
}

/// The smallest step of `s` of the continuation along the joints' straight path from home.
const SMALLEST_STEP: Real = 1.0 / 1024.0;

/// Most Newton steps a step of the continuation may take.
const STEP_ITERATIONS: usize = 10;

/// A continuation step's solution may lie at most this fraction of the first-order
/// prediction's length from the prediction (plus 1 µm): further, and it may have jumped to
/// another solution.
const CORRECTION_RATIO: Real = 0.5;

/// Forward kinematics in the machine's own assembly mode: the solution connected to home.
///
/// Newton's method ([`forward_kinematics_with`]) from home is taken when every Jacobian it
/// built on the way had the sign of `det J` at home: no iterate crossed a parallel
/// singularity. Otherwise the pose is followed from home along the straight path of the
/// joint values, `q(s) = q_home + s (q - q_home)` for `s` from 0 to 1, by Newton's method
/// from each step's solution to the next, starting with half the path: a step is halved
/// (down to 1/1024) whenever its solve fails, takes more than 10 iterations, meets a
/// Jacobian with another sign than at home, or ends further from its first-order prediction
/// `J⁻¹ Δq` than half the prediction's length (it may have jumped to another solution), and
/// doubled after one that succeeds. The endpoint is the pose the machine's own mode reaches.
/// Where the path cannot be followed so (it leads out of the machine's own mode), the plain
/// solve's answer is returned with [`ModeSolution::other_mode`] set, or its error when it
/// failed too.
///
/// A pose beyond a parallel singularity from home (where `det J` has the other sign) is in
/// another mode: its joint vector comes back as the machine's own solution, another pose.
///
/// # Errors
/// [`Error::InvalidInput`] for a joint vector that is not finite; otherwise as
/// [`forward_kinematics_with`], when neither the path nor the plain solve converges.
pub fn forward_kinematics_own_mode(
    platform: &Platform,
    joints: &JointVector,
    options: &FkOptions,
) -> Result<ModeSolution> {
    joints.ensure_finite("joints")?;
    let target = joints.to_vector() - platform.reading_offsets().to_vector();
    let home = Placement::from_pose(&Pose::HOME, platform.home_height());
    let direct = newton(platform, &target, home, options);
    if let Ok((fk, path)) = &direct
        && path.constant
    {
        return Ok(ModeSolution {
            fk: *fk,
            det_sign: path.last,
            other_mode: false,
            continued: false,
        });
    }
    let at_home = constraint_state(platform, &home);
    let home_sign = determinant_sign(
        &jacobian_from_axes(&at_home.arms, &at_home.slideways, &at_home.axes).lu(),
    );
    let start = at_home.joints;
    let along = target - start;
    let step_options = FkOptions {
        max_iterations: STEP_ITERATIONS,
        ..*options
    };
    let (mut s, mut step, mut placement, mut iterations) = (0.0, 0.5, home, 0);
    while step >= SMALLEST_STEP {
        let next = (s + step).min(1.0);
        let q = start + along * next;
        let accepted = newton(platform, &q, placement, &step_options)
            .ok()
            .filter(|(_, path)| {
                path.constant
                    && path.first == home_sign
                    && path.correction <= CORRECTION_RATIO * path.first_step + 1e-6
            });
        match accepted {
            Some((fk, path)) => {
                iterations += fk.iterations;
                if next >= 1.0 {
                    return Ok(ModeSolution {
                        fk: ForwardKinematics { iterations, ..fk },
                        det_sign: path.last,
                        other_mode: false,
                        continued: true,
                    });
                }
                (s, placement) = (next, fk.placement);
                step = (2.0 * step).min(1.0 - s);
            }
            None => step *= 0.5,
        }
    }
    let (fk, path) = direct?;
    Ok(ModeSolution {
        fk,
        det_sign: path.last,
        other_mode: true,
        continued: true,
    })
}
