//! Singularity analysis of a pose (part of issue 5): how far the Jacobian is from losing
//! rank, of which kind, and in which direction the platform would move uncontrolled.
//!
//! With `q̇ = J (v, ω)` (see [`crate::jacobian()`]) two things can go wrong:
//! - a **serial** (type I) singularity, where a leg's own chain (carriage P, revolute R, leg
//!   P) loses a degree of freedom: the joint point moves at `ḋ u + l̇ w + l θ̇ (u × w)`, whose
//!   three directions are independent unless the leg length `l` is zero;
//! - a **parallel** (type II) singularity, where `J` itself loses rank: some twist `(v, ω)`
//!   needs no joint rate at all, so the locked actuators no longer hold the platform and it
//!   can move along that twist.

use crate::error::Result;
use crate::geometry::Platform;
use crate::jacobian::{Twist, jacobian};
use crate::kinematics::inverse_kinematics;
use crate::math::{Matrix6, Real, Vector3};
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
}

/// The singularity analysis of a pose.
///
/// # Errors
/// [`crate::Error::InvalidInput`] for a non-finite pose or overflowing joint values.
pub fn singularity(platform: &Platform, pose: &Pose) -> Result<SingularityReport> {
    let ik = inverse_kinematics(platform, pose)?;
    let j = jacobian(platform, pose)?;
    let r = platform.platform_radius();
    let scaled = Matrix6::from_fn(|row, c| if c < 3 { j[(row, c)] } else { j[(row, c)] / r });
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
    })
}
