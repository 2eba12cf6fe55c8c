//! The platform's motion at one instant ([`MotionState`]: pose, twist and its derivative) and
//! what it makes the legs do ([`leg_motions`]: each carriage's, leg's and tilt's position, rate
//! and acceleration).

use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::Placement;
use crate::kinematics::jacobian::{Twist, euler_rate_matrix_platform};
use crate::math::{Real, Vector3};
use crate::pose::Pose;

/// The platform's motion at one instant: pose, twist and its time derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionState {
    /// The pose (home-relative).
    pub pose: Pose,
    /// Velocity of the platform origin (m/s) and angular velocity (rad/s), in `{B}`.
    pub twist: Twist,
    /// Their time derivatives: acceleration of the platform origin (m/s²) and angular
    /// acceleration (rad/s²), in `{B}`.
    pub acceleration: Twist,
}

impl MotionState {
    /// Checks that the pose, the twist and its derivative are finite.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming what is not.
    pub fn ensure_finite(&self) -> Result<()> {
        self.pose.ensure_finite("pose")?;
        let finite = |v: &Vector3| v.iter().all(|x| x.is_finite());
        if [
            self.twist.linear,
            self.twist.angular,
            self.acceleration.linear,
            self.acceleration.angular,
        ]
        .iter()
        .all(finite)
        {
            Ok(())
        } else {
            Err(Error::InvalidInput {
                what: "motion".into(),
                reason: "a rate or acceleration is not a finite number".into(),
            })
        }
    }

    /// At rest at a pose.
    #[must_use]
    pub fn at_rest(pose: Pose) -> Self {
        let zero = Twist {
            linear: Vector3::zeros(),
            angular: Vector3::zeros(),
        };
        Self {
            pose,
            twist: zero,
            acceleration: zero,
        }
    }

    /// From the pose and its component rates and accelerations (`[ẋ, ẏ, ż, roll̇, pitcḣ,
    /// yaẇ]`, m/s and rad/s; likewise the second derivatives): the angular velocity by paper
    /// eq. 13 in `{B}`, `ω = ψ̇ z + θ̇ Rz y + φ̇ Rz Ry x`, and its derivative
    /// `α = ψ̈ z + θ̈ Rz y + φ̈ Rz Ry x + ψ̇ z × θ̇ Rz y + (ψ̇ z + θ̇ Rz y) × φ̇ Rz Ry x`.
    #[must_use]
    pub fn from_pose_derivatives(pose: Pose, rates: &[Real; 6], accelerations: &[Real; 6]) -> Self {
        let (roll_rate, pitch_rate, yaw_rate) = (rates[3], rates[4], rates[5]);
        let (sy, cy) = pose.yaw.sin_cos();
        let (sp, cp) = pose.pitch.sin_cos();
        let z = Vector3::z();
        let y1 = Vector3::new(-sy, cy, 0.0); // Rz ŷ
        let x2 = Vector3::new(cy * cp, sy * cp, -sp); // Rz Ry x̂
        let frame = yaw_rate * z + pitch_rate * y1;
        let omega = frame + roll_rate * x2;
        let alpha = accelerations[5] * z
            + accelerations[4] * y1
            + accelerations[3] * x2
            + (yaw_rate * z).cross(&(pitch_rate * y1))
            + frame.cross(&(roll_rate * x2));
        Self {
            pose,
            twist: Twist {
                linear: Vector3::new(rates[0], rates[1], rates[2]),
                angular: omega,
            },
            acceleration: Twist {
                linear: Vector3::new(accelerations[0], accelerations[1], accelerations[2]),
                angular: alpha,
            },
        }
    }
}

/// The Euler-angle rates of an angular velocity in `{B}` (inverse of paper eq. 13), `None` at
/// pitch ±90°.
#[must_use]
pub fn euler_rates(pose: &Pose, omega: &Vector3) -> Option<Vector3> {
    let e = euler_rate_matrix_platform(pose.roll, pose.pitch);
    e.try_inverse()
        .map(|inverse| inverse * (pose.rotation().transpose() * omega))
}

/// The motion of a turntable that carries the whole mechanism about the z axis of `{B}`
/// through its origin: its rate Ω (rad/s) and acceleration Ω̇ (rad/s²), positive
/// anticlockwise seen from above.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TurntableMotion {
    /// Rate Ω, rad/s.
    pub rate: Real,
    /// Acceleration Ω̇, rad/s².
    pub acceleration: Real,
}

/// The state of one leg in a motion (SI, `{B}`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegMotion {
    /// Carriage coordinate `d_i`, its rate and acceleration.
    pub slide: [Real; 3],
    /// Leg length `l_i`, its rate and acceleration.
    pub length: [Real; 3],
    /// Tilt rate `θ̇_i` and acceleration `θ̈_i` about `u_i`.
    pub tilt_rate: [Real; 2],
    /// Slideway direction `u_i`.
    pub u: Vector3,
    /// Leg axis `w_i` (from the revolute axis to the spherical joint).
    pub w: Vector3,
    /// Tilt direction `t_i = u_i × w_i = dw_i/dθ_i`.
    pub t: Vector3,
    /// The revolute axis point `b_i`.
    pub b: Vector3,
    /// The spherical joint `P_i`.
    pub joint: Vector3,
}

/// The legs' positions, rates and accelerations for a platform motion: with
/// `P_i - b_i = l_i w_i`, `P̈ = d̈ u + l̈ w + 2 l̇ θ̇ t + l θ̈ t - l θ̇² w`.
///
/// # Errors
/// [`Error::InvalidInput`] for a non-finite state; [`Error::Singular`] for a leg of zero
/// length (a serial singularity: its direction is lost).
pub fn leg_motions(platform: &Platform, state: &MotionState) -> Result<[LegMotion; 3]> {
    state.ensure_finite()?;
    let placement = Placement::from_pose(&state.pose, platform.home_height());
    let (v, omega) = (state.twist.linear, state.twist.angular);
    let (a, alpha) = (state.acceleration.linear, state.acceleration.angular);
    let mut out = [LegMotion {
        slide: [0.0; 3],
        length: [0.0; 3],
        tilt_rate: [0.0; 2],
        u: Vector3::zeros(),
        w: Vector3::zeros(),
        t: Vector3::zeros(),
        b: Vector3::zeros(),
        joint: Vector3::zeros(),
    }; 3];
    for (i, s) in platform.slideways().iter().enumerate() {
        let arm = placement.rotation * platform.platform_joints()[i];
        let joint = placement.origin + arm;
        let joint_rate = v + omega.cross(&arm);
        let joint_accel = a + alpha.cross(&arm) + omega.cross(&omega.cross(&arm));
        let u = s.direction;
        let d = (joint - s.start).dot(&u);
        let b = s.start + u * d;
        let leg = joint - b;
        let l = leg.norm();
        if l.is_nan() || l <= 1e-12 {
            return Err(Error::Singular {
                condition: Real::INFINITY,
            });
        }
        let w = leg / l;
        let t = u.cross(&w);
        let (d_rate, l_rate, tilt_rate) = (
            u.dot(&joint_rate),
            w.dot(&joint_rate),
            t.dot(&joint_rate) / l,
        );
        let d_accel = u.dot(&joint_accel);
        let l_accel = w.dot(&joint_accel) + l * tilt_rate * tilt_rate;
        let tilt_accel = (t.dot(&joint_accel) - 2.0 * l_rate * tilt_rate) / l;
        out[i] = LegMotion {
            slide: [d, d_rate, d_accel],
            length: [l, l_rate, l_accel],
            tilt_rate: [tilt_rate, tilt_accel],
            u,
            w,
            t,
            b,
            joint,
        };
    }
    Ok(out)
}
