//! Inverse kinematics in closed form and reachability (SPEC.md "Inverse kinematics").

use crate::error::{Error, LimitKind, Result, Violation};
use crate::geometry::Platform;
use crate::math::{Matrix3, Real, Vector3};
use crate::pose::{JointVector, Pose};

/// Where the platform frame `{P}` is in `{B}`: origin `T` (metres) and rotation `R`.
///
/// This is the form the solvers work in; [`Pose`] is the home-relative form users speak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Platform origin `T` in `{B}`, metres.
    pub origin: Vector3,
    /// Rotation `R` from `{P}` to `{B}`.
    pub rotation: Matrix3,
}

impl Placement {
    /// The placement of a home-relative pose on a machine whose home height is `home_height`
    /// (metres).
    #[inline]
    #[must_use]
    pub fn from_pose(pose: &Pose, home_height: Real) -> Self {
        Self {
            origin: pose.origin(home_height),
            rotation: pose.rotation(),
        }
    }

    /// The home-relative pose of this placement (Euler angles by
    /// [`crate::math::euler_from_rotation`]).
    #[must_use]
    pub fn to_pose(&self, home_height: Real) -> Pose {
        let (roll, pitch, yaw) = crate::math::euler_from_rotation(&self.rotation);
        Pose::new(
            self.origin.x,
            self.origin.y,
            self.origin.z - home_height,
            roll,
            pitch,
            yaw,
        )
    }
}

/// The state of one leg at a pose, in `{B}` (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegState {
    /// Carriage coordinate `d_i` along the slideway from its start, metres.
    pub slide: Real,
    /// Leg length `l_i = |P_i - b_i|`, metres.
    pub length: Real,
    /// Point `b_i = a_i + d_i u_i` where the leg's axis meets the revolute axis, in `{B}`.
    pub carriage: Vector3,
    /// Spherical joint centre `P_i = T + R p_i`, in `{B}`.
    pub joint: Vector3,
    /// Arm `m_i = R p_i` from the platform origin to the joint, in `{B}`.
    pub arm: Vector3,
    /// Unit leg axis `w_i = (P_i - b_i) / l_i` (the paper's `i_i`, eq. 7), in `{B}`.
    pub axis: Vector3,
    /// Slideway direction `u_i`, in `{B}` (the revolute joint's axis).
    pub slideway: Vector3,
    /// `cos θ_i` and `sin θ_i` of the leg tilt (see [`LegState::tilt`]).
    tilt_cos_sin: (Real, Real),
    /// Cosine of the angle between the leg axis and its spherical joint's cone axis.
    cone_cos: Real,
}

impl LegState {
    /// The leg's tilt θ_i about its slideway axis `u_i` (radians, right-handed about `u_i`):
    /// 0 when the leg is upright, negative when it leans towards the base centre (as at home
    /// on the symmetric machine), so that `w_i = cos θ_i v_i + sin θ_i n_i` with
    /// `n_i = u_i × v_i`.
    #[inline]
    #[must_use]
    pub fn tilt(&self) -> Real {
        libm::atan2(self.tilt_cos_sin.1, self.tilt_cos_sin.0)
    }

    /// The angle (radians) between the leg axis and the cone axis of its spherical joint (the
    /// leg's direction at home, carried with the platform).
    #[inline]
    #[must_use]
    pub fn cone_angle(&self) -> Real {
        libm::acos(self.cone_cos.clamp(-1.0, 1.0))
    }

    /// The leg frame of paper eqs. 7-10 as a rotation from the leg frame `{i}` to `{B}`: its
    /// columns are `i_i = w_i` (along the leg), `j_i = -u_i` and `k_i = i_i × j_i`.
    ///
    /// The paper defines `j_i = i_i × (-k) / |i_i × (-k)|`, which is `-u_i` whenever the leg
    /// leans towards the base centre (every reachable pose of the symmetric machine) but flips
    /// sign as a leg passes upright and is undefined there; `-u_i` is the same frame without
    /// the jump. (Eq. 10 prints the matrix transposed: its rows are the frame's axes.)
    #[must_use]
    pub fn frame(&self) -> Matrix3 {
        let i = self.axis;
        let j = -self.slideway;
        let k = i.cross(&j);
        Matrix3::from_columns(&[i, j, k])
    }
}

/// The full inverse kinematics of one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseKinematics {
    /// The joint vector `q = (d1, d2, d3, l1, l2, l3)`, metres.
    pub joints: JointVector,
    /// Each leg's state.
    pub legs: [LegState; 3],
    /// Every violated limit; empty when the pose is reachable.
    pub violations: Vec<Violation>,
    /// Each carriage's distance to the nearer end of its travel, metres (negative outside).
    pub slide_margin: [Real; 3],
    /// Each leg's distance to the nearer end of its length range, metres (negative outside).
    pub leg_margin: [Real; 3],
}

impl InverseKinematics {
    /// Whether every limit holds.
    #[must_use]
    pub fn is_reachable(&self) -> bool {
        self.violations.is_empty()
    }

    /// `Ok(self)` when reachable, else [`Error::Unreachable`] with the violations.
    ///
    /// # Errors
    /// [`Error::Unreachable`] when any limit is violated.
    pub fn into_reachable(self) -> Result<Self> {
        if self.violations.is_empty() {
            Ok(self)
        } else {
            Err(Error::Unreachable {
                violations: self.violations,
            })
        }
    }
}

/// The legs of a platform at a placement: the closed form of SPEC.md.
///
/// `P_i = T + R p_i`, `d_i = (P_i - a_i)·u_i`, `b_i = a_i + d_i u_i`, `l_i = |P_i - b_i|`
/// (paper eqs. 3-6; the leg stays orthogonal to its slideway). No checks: see
/// [`inverse_kinematics`].
#[must_use]
#[inline]
pub fn legs_at(platform: &Platform, placement: &Placement) -> [LegState; 3] {
    [
        leg_at(platform, placement, 0),
        leg_at(platform, placement, 1),
        leg_at(platform, placement, 2),
    ]
}

#[inline(always)]
fn leg_at(platform: &Platform, placement: &Placement, i: usize) -> LegState {
    let s = &platform.slideways()[i];
    let arm = placement.rotation * platform.platform_joints()[i];
    let joint = placement.origin + arm;
    let slide = (joint - s.start).dot(&s.direction);
    let carriage = s.start + s.direction * slide;
    let leg = joint - carriage;
    let length = leg.norm();
    let axis = if length > 0.0 {
        leg / length
    } else {
        s.upright
    };
    let cone_axis = placement.rotation * platform.cone_axes()[i];
    LegState {
        slide,
        length,
        carriage,
        joint,
        arm,
        axis,
        slideway: s.direction,
        tilt_cos_sin: (axis.dot(&s.upright), axis.dot(&s.tilt_reference)),
        cone_cos: axis.dot(&cone_axis),
    }
}

/// The joint vector of a pose, and nothing else: the fastest path (no limits checked).
///
/// # Errors
/// [`Error::InvalidInput`] when the pose has a non-finite component or the joint values
/// overflow.
#[inline]
pub fn joint_vector(platform: &Platform, pose: &Pose) -> Result<JointVector> {
    check_pose(pose)?;
    let placement = Placement::from_pose(pose, platform.home_height());
    let slideways = platform.slideways();
    let joints = platform.platform_joints();
    let offsets = platform.reading_offsets();
    let mut q = JointVector::default();
    for i in 0..3 {
        let s = &slideways[i];
        let p = placement.origin + placement.rotation * joints[i] - s.start;
        let d = p.dot(&s.direction);
        q.slide[i] = d + offsets.slide[i];
        // |P - b|² = |P - a|² - d²: the leg is orthogonal to its slideway.
        q.leg[i] = (p.norm_squared() - d * d).max(0.0).sqrt() + offsets.leg[i];
    }
    check_joints(&q)?;
    Ok(q)
}

/// [`Error::InvalidInput`] naming the first non-finite component of a pose.
#[inline]
pub(crate) fn check_pose(pose: &Pose) -> Result<()> {
    pose.ensure_finite("pose")
}

#[inline]
fn check_joints(q: &JointVector) -> Result<()> {
    if !q.to_array().iter().all(|v| v.is_finite()) {
        Err(Error::InvalidInput {
            what: "pose".into(),
            reason: "is so far out that the joint values overflow".into(),
        })
    } else {
        Ok(())
    }
}

/// The least distance (metres) of any joint from the nearer end of its range at a pose:
/// negative when some joint is out of range. `None` when the platform has optional limits
/// (their margins are not lengths) or the pose is not finite.
///
/// Every joint rate is at most 1 m/s per m/s of platform translation and at most
/// `max |p_i|` m/s per rad/s of rotation (the rows of `J` are unit vectors and arms), so a
/// pose this far inside its ranges stays reachable for that much motion: the single-axis
/// search uses this to skip steps it knows are reachable.
#[inline]
#[must_use]
pub fn joint_margin(platform: &Platform, pose: &Pose) -> Option<Real> {
    if platform.limits().has_optional() {
        return None;
    }
    let q = joint_vector(platform, pose).ok()?;
    let [l_min, l_max] = platform.leg_length_range();
    let mut margin = Real::INFINITY;
    for i in 0..3 {
        let s_max = platform.slideways()[i].length;
        margin = margin
            .min(q.slide[i])
            .min(s_max - q.slide[i])
            .min(q.leg[i] - l_min)
            .min(l_max - q.leg[i]);
    }
    Some(margin)
}

/// Whether a pose is reachable: the cheapest test of every limit.
///
/// Without optional limits this is the joint vector and its ranges only; with them, the
/// full [`inverse_kinematics`]. A pose that is not finite is not reachable.
#[inline]
#[must_use]
pub fn is_reachable(platform: &Platform, pose: &Pose) -> bool {
    if platform.limits().has_optional() {
        return inverse_kinematics(platform, pose).is_ok_and(|ik| ik.is_reachable());
    }
    let Ok(q) = joint_vector(platform, pose) else {
        return false;
    };
    let [l_min, l_max] = platform.leg_length_range();
    (0..3).all(|i| {
        let s_max = platform.slideways()[i].length;
        q.slide[i] >= 0.0 && q.slide[i] <= s_max && q.leg[i] >= l_min && q.leg[i] <= l_max
    })
}

/// Inverse kinematics of a home-relative pose in closed form, with every leg's state and the
/// reachability of the pose (SPEC.md "Inverse kinematics"; paper eqs. 3-10).
///
/// An unreachable pose is not an error: its joint values are still computed and its
/// `violations` list each limit crossed.
///
/// # Errors
/// [`Error::InvalidInput`] when the pose has a non-finite component, or is so far out that the
/// joint values overflow.
///
/// # Example
/// ```
/// use trislide::{Platform, Pose, inverse_kinematics};
/// let machine = Platform::paper_optimum();
/// let ik = inverse_kinematics(&machine, &Pose::HOME).unwrap();
/// // At home every carriage is mid-travel and every leg sqrt(150² + 550²) mm long.
/// assert!((ik.joints.slide[0] - 0.135).abs() < 1e-12);
/// assert!((ik.joints.leg[0] - 0.150f64.hypot(0.550)).abs() < 1e-12);
/// assert!(ik.is_reachable());
/// ```
#[inline]
pub fn inverse_kinematics(platform: &Platform, pose: &Pose) -> Result<InverseKinematics> {
    check_pose(pose)?;
    let placement = Placement::from_pose(pose, platform.home_height());
    inverse_kinematics_at(platform, &placement)
}

/// [`inverse_kinematics`] for a placement `(T, R)` rather than a home-relative pose.
///
/// # Errors
/// [`Error::InvalidInput`] when the placement is not finite or the joint values overflow.
#[inline]
pub fn inverse_kinematics_at(
    platform: &Platform,
    placement: &Placement,
) -> Result<InverseKinematics> {
    inverse_kinematics_reusing(platform, placement, Vec::new())
}

/// [`inverse_kinematics_at`] writing the violations into `violations` (cleared first), so
/// that a batch reuses one list's memory from pose to pose: take the list back from the
/// answer's `violations` for the next call.
///
/// # Errors
/// As [`inverse_kinematics_at`].
#[inline]
pub fn inverse_kinematics_reusing(
    platform: &Platform,
    placement: &Placement,
    mut violations: Vec<Violation>,
) -> Result<InverseKinematics> {
    violations.clear();
    if !placement.origin.iter().all(|v| v.is_finite())
        || !placement.rotation.iter().all(|v| v.is_finite())
    {
        return Err(Error::InvalidInput {
            what: "placement".into(),
            reason: "must be finite".into(),
        });
    }
    let legs = legs_at(platform, placement);
    let offsets = platform.reading_offsets();
    let joints = JointVector {
        slide: std::array::from_fn(|i| legs[i].slide + offsets.slide[i]),
        leg: std::array::from_fn(|i| legs[i].length + offsets.leg[i]),
    };
    check_joints(&joints)?;
    let [l_min, l_max] = platform.leg_length_range();
    let mut slide_margin = [0.0; 3];
    let mut leg_margin = [0.0; 3];
    for (i, leg) in legs.iter().enumerate() {
        let s_max = platform.slideways()[i].length;
        slide_margin[i] = leg.slide.min(s_max - leg.slide);
        leg_margin[i] = (leg.length - l_min).min(l_max - leg.length);
        let mut check = |limit, value: Real, bound: Real, below: bool| {
            if (below && value < bound) || (!below && value > bound) {
                violations.push(Violation {
                    limit,
                    leg: i + 1,
                    other_leg: None,
                    value,
                    bound,
                });
            }
        };
        check(LimitKind::SlideMin, leg.slide, 0.0, true);
        check(LimitKind::SlideMax, leg.slide, s_max, false);
        check(LimitKind::LegMin, leg.length, l_min, true);
        check(LimitKind::LegMax, leg.length, l_max, false);
        let limits = platform.limits();
        if let Some(cone) = limits.spherical_joint_cone {
            check(LimitKind::SphericalCone, leg.cone_angle(), cone, false);
        }
        if let Some([lo, hi]) = limits.leg_tilt_range {
            let tilt = leg.tilt();
            check(LimitKind::TiltMin, tilt, lo, true);
            check(LimitKind::TiltMax, tilt, hi, false);
        }
    }
    if let Some(clearance) = platform.limits().leg_clearance {
        for (i, j) in [(0, 1), (1, 2), (0, 2)] {
            let distance = segment_distance(
                legs[i].carriage,
                legs[i].joint,
                legs[j].carriage,
                legs[j].joint,
            );
            if distance < clearance {
                violations.push(Violation {
                    limit: LimitKind::Clearance,
                    leg: i + 1,
                    other_leg: Some(j + 1),
                    value: distance,
                    bound: clearance,
                });
            }
        }
    }
    Ok(InverseKinematics {
        joints,
        legs,
        violations,
        slide_margin,
        leg_margin,
    })
}

/// The shortest distance between segments `[p0, p1]` and `[q0, q1]` (any frame, metres).
///
/// The closest points are found by minimising over both segment parameters with clamping
/// (Ericson, *Real-Time Collision Detection*, 5.1.9).
#[must_use]
pub fn segment_distance(p0: Vector3, p1: Vector3, q0: Vector3, q1: Vector3) -> Real {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let eps = 1e-18;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s = if denom > eps {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}
