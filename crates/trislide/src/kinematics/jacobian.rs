//! The Jacobian and velocities (SPEC.md "Velocities and the Jacobian"; paper eqs. 13, 16-21).

use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::inverse::{LegState, Placement, check_pose, legs_at};
use crate::math::{Matrix3, Matrix6, Real, Vector3, Vector6};
use crate::pose::{JointVector, Pose};

/// A rigid-body velocity of the platform in `{B}`: the velocity `v` of the platform origin
/// (m/s) and the angular velocity `ω` (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Velocity of the platform origin, m/s, in `{B}`.
    pub linear: Vector3,
    /// Angular velocity, rad/s, in `{B}`.
    pub angular: Vector3,
}

impl Twist {
    /// As the 6-vector `(v, ω)`.
    #[must_use]
    pub fn to_vector(&self) -> Vector6 {
        Vector6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }

    /// From the 6-vector `(v, ω)`.
    #[must_use]
    pub fn from_vector(v: &Vector6) -> Self {
        Self {
            linear: Vector3::new(v[0], v[1], v[2]),
            angular: Vector3::new(v[3], v[4], v[5]),
        }
    }
}

/// The Jacobian rows of legs already solved: row `i` is `[u_iᵀ, (m_i × u_i)ᵀ]` (carriage `i`)
/// and row `3 + i` is `[w_iᵀ, (m_i × w_i)ᵀ]` (leg `i`).
#[must_use]
pub fn jacobian_of_legs(legs: &[LegState; 3]) -> Matrix6 {
    jacobian_from_axes(
        &legs.map(|l| l.arm),
        &legs.map(|l| l.slideway),
        &legs.map(|l| l.axis),
    )
}

/// The Jacobian from each leg's arm `m_i = R p_i`, slideway direction `u_i` and leg axis `w_i`
/// (all in `{B}`): the rows of [`jacobian_of_legs`].
#[inline]
#[must_use]
pub fn jacobian_from_axes(
    arms: &[Vector3; 3],
    slideways: &[Vector3; 3],
    axes: &[Vector3; 3],
) -> Matrix6 {
    let mut j = Matrix6::zeros();
    for i in 0..3 {
        let mu = arms[i].cross(&slideways[i]);
        let mw = arms[i].cross(&axes[i]);
        for c in 0..3 {
            j[(i, c)] = slideways[i][c];
            j[(i, 3 + c)] = mu[c];
            j[(3 + i, c)] = axes[i][c];
            j[(3 + i, 3 + c)] = mw[c];
        }
    }
    j
}

/// The 6×6 Jacobian `J` with `q̇ = J (v, ω)` at a pose: rows in joint order
/// `(d1, d2, d3, l1, l2, l3)`, columns `(v, ω)` in `{B}` (SI units).
///
/// `ḋ_i = u_i·(v + ω × m_i)` and `l̇_i = w_i·(v + ω × m_i)`. The paper's `Φ_x` (eq. 21) is the
/// same matrix up to row scaling (its leg rows are `2 L_i = 2 l_i w_i`) and row order.
///
/// # Errors
/// [`Error::InvalidInput`] for a non-finite pose.
pub fn jacobian(platform: &Platform, pose: &Pose) -> Result<Matrix6> {
    check_pose(pose)?;
    let placement = Placement::from_pose(pose, platform.home_height());
    Ok(jacobian_of_legs(&legs_at(platform, &placement)))
}

/// The sign of `det J` at a pose (`+1` or `-1`, its side of the parallel singularity), or
/// `None` where `J` is singular or cannot be formed (a non-finite pose).
#[must_use]
pub fn det_sign(platform: &Platform, pose: &Pose) -> Option<i8> {
    let det = jacobian(platform, pose).ok()?.determinant();
    if det > 0.0 {
        Some(1)
    } else if det < 0.0 {
        Some(-1)
    } else {
        None
    }
}

/// `J` with its angular columns divided by `r_p` (the platform joints' radius, metres), so
/// that its singular values and condition number have no units: the measure of
/// [`crate::design::workspace::dexterity`], [`crate::kinematics::singularity::singularity`] and
/// [`crate::tracking`].
#[must_use]
pub fn scaled_jacobian(platform: &Platform, j: &Matrix6) -> Matrix6 {
    let r = platform.platform_radius();
    Matrix6::from_fn(|row, c| if c < 3 { j[(row, c)] } else { j[(row, c)] / r })
}

/// The 2-norm condition number `σ_max / σ_min` of a matrix (infinite when singular).
#[must_use]
pub fn condition_number(j: &Matrix6) -> Real {
    let sv = j.singular_values();
    let max = sv.max();
    let min = sv.min();
    if min > 0.0 { max / min } else { Real::INFINITY }
}

/// Condition number above which [`forward_velocity`] calls the Jacobian singular.
pub const SINGULAR_CONDITION: Real = 1e12;

/// Inverse velocity: the joint rates `q̇ = J (v, ω)` (m/s) of a platform twist at a pose.
///
/// # Errors
/// [`Error::InvalidInput`] for a non-finite pose.
pub fn inverse_velocity(platform: &Platform, pose: &Pose, twist: &Twist) -> Result<JointVector> {
    let j = jacobian(platform, pose)?;
    Ok(JointVector::from_vector(&(j * twist.to_vector())))
}

/// Forward velocity: the platform twist `(v, ω) = J⁻¹ q̇` that joint rates (m/s) produce.
///
/// # Errors
/// [`Error::Singular`] when the Jacobian's condition number exceeds [`SINGULAR_CONDITION`]
/// (the joint rates do not determine the twist there), [`Error::InvalidInput`] for a
/// non-finite pose or rates.
pub fn forward_velocity(platform: &Platform, pose: &Pose, rates: &JointVector) -> Result<Twist> {
    rates.ensure_finite("rates")?;
    let j = jacobian(platform, pose)?;
    let condition = condition_number(&j);
    if condition > SINGULAR_CONDITION {
        return Err(Error::Singular { condition });
    }
    j.lu()
        .solve(&rates.to_vector())
        .map(|x| Twist::from_vector(&x))
        .ok_or(Error::Singular { condition })
}

/// Paper eq. 13: the angular velocity in the platform frame `{P}` (rad/s) produced by Euler
/// rates `(roll̇, pitcḣ, yaẇ)` (rad/s) at angles `roll`, `pitch` (radians), for
/// `R = Rz(yaw) Ry(pitch) Rx(roll)`.
///
/// `ω_P = (φ̇ - ψ̇ sin θ, θ̇ cos φ + ψ̇ cos θ sin φ, ψ̇ cos θ cos φ - θ̇ sin φ)`. (The paper's
/// first line reads "k''" where it means the x''-axis; its matrix gives components in `{P}`.)
#[must_use]
pub fn euler_rate_matrix_platform(roll: Real, pitch: Real) -> Matrix3 {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    Matrix3::new(1.0, 0.0, -sp, 0.0, cr, cp * sr, 0.0, -sr, cp * cr)
}

/// The angular velocity in `{B}` (rad/s) of Euler rates `[roll̇, pitcḣ, yaẇ]` (rad/s) at a
/// pose: `ω_B = R · E(roll, pitch) · rates` with `E` from [`euler_rate_matrix_platform`].
#[must_use]
pub fn euler_rates_to_angular_velocity(pose: &Pose, rates: &Vector3) -> Vector3 {
    pose.rotation() * (euler_rate_matrix_platform(pose.roll, pose.pitch) * rates)
}

/// The Euler rates `[roll̇, pitcḣ, yaẇ]` (rad/s) of an angular velocity in `{B}` (rad/s).
///
/// # Errors
/// [`Error::Singular`] at pitch = ±90°, where the Euler angles lose a degree of freedom.
pub fn angular_velocity_to_euler_rates(pose: &Pose, omega: &Vector3) -> Result<Vector3> {
    let cp = pose.pitch.cos();
    if cp.abs() < 1e-12 {
        return Err(Error::Singular {
            condition: Real::INFINITY,
        });
    }
    let omega_p = pose.rotation().transpose() * omega;
    euler_rate_matrix_platform(pose.roll, pose.pitch)
        .try_inverse()
        .map(|inv| inv * omega_p)
        .ok_or(Error::Singular {
            condition: Real::INFINITY,
        })
}

/// The twist `(v, ω)` in `{B}` of a pose moving at Euler rates: `v = (ẋ, ẏ, ż)` (m/s) and
/// `ω` from [`euler_rates_to_angular_velocity`]. `rates` is
/// `[ẋ, ẏ, ż, roll̇, pitcḣ, yaẇ]` in m/s and rad/s.
#[must_use]
pub fn twist_from_pose_rates(pose: &Pose, rates: &[Real; 6]) -> Twist {
    Twist {
        linear: Vector3::new(rates[0], rates[1], rates[2]),
        angular: euler_rates_to_angular_velocity(pose, &Vector3::new(rates[3], rates[4], rates[5])),
    }
}

/// Each leg's tilt rate `θ̇_i` (rad/s) about its slideway axis `u_i` for a platform twist: the
/// paper's link angular velocity `ω_i = θ̇_i`.
///
/// The joint moves at `Ṗ_i = v + ω × m_i = ḋ_i u_i + l̇_i w_i + l_i θ̇_i (u_i × w_i)`, so
/// `θ̇_i = Ṗ_i · (u_i × w_i) / l_i`.
///
/// # Errors
/// [`Error::InvalidInput`] for a non-finite pose; [`Error::Singular`] for a leg of zero length.
pub fn leg_tilt_rates(platform: &Platform, pose: &Pose, twist: &Twist) -> Result<[Real; 3]> {
    check_pose(pose)?;
    let legs = legs_at(
        platform,
        &Placement::from_pose(pose, platform.home_height()),
    );
    let mut rates = [0.0; 3];
    for (rate, leg) in rates.iter_mut().zip(&legs) {
        if leg.length.is_nan() || leg.length <= 0.0 {
            return Err(Error::Singular {
                condition: Real::INFINITY,
            });
        }
        let joint_velocity = twist.linear + twist.angular.cross(&leg.arm);
        *rate = joint_velocity.dot(&leg.slideway.cross(&leg.axis)) / leg.length;
    }
    Ok(rates)
}
