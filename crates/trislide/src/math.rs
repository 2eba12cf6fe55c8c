//! The maths vocabulary of the crate, aliased once (as parry's `math` module does).
//!
//! Everything here is SI: lengths in metres, angles in radians.

/// The scalar type of every computation.
pub type Real = f64;
/// A 3-vector (a point or a direction in some frame; each use says which).
pub type Vector3 = nalgebra::Vector3<Real>;
/// A 3×3 matrix.
pub type Matrix3 = nalgebra::Matrix3<Real>;
/// A 6-vector: a joint vector `(d1, d2, d3, l1, l2, l3)` or a twist `(v, ω)`.
pub type Vector6 = nalgebra::Vector6<Real>;
/// A 6×6 matrix, such as the Jacobian.
pub type Matrix6 = nalgebra::Matrix6<Real>;
/// A rotation matrix, from one frame to another.
pub type Rotation3 = nalgebra::Rotation3<Real>;

/// Millimetres per metre: multiply metres by this to get millimetres.
pub const MM_PER_M: Real = 1000.0;

/// Converts millimetres to metres.
#[inline]
#[must_use]
pub fn mm(value_mm: Real) -> Real {
    value_mm / MM_PER_M
}

/// Converts degrees to radians.
#[inline]
#[must_use]
pub fn deg(value_deg: Real) -> Real {
    value_deg.to_radians()
}

/// The rotation `R = Rz(yaw) · Ry(pitch) · Rx(roll)` of paper eq. 2 (angles in radians).
///
/// It maps vectors given in the platform frame `{P}` to the base frame `{B}`.
///
/// The sines and cosines come from the `libm` crate (musl's kernels, within 1 ulp), which
/// inlines and is about a third faster here than the platform's `sin_cos`.
#[inline]
#[must_use]
pub fn rotation_from_euler(roll: Real, pitch: Real, yaw: Real) -> Matrix3 {
    let (sr, cr) = libm::sincos(roll);
    let (sp, cp) = libm::sincos(pitch);
    let (sy, cy) = libm::sincos(yaw);
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

/// The angles `(roll, pitch, yaw)` in radians of a rotation `R = Rz(yaw) Ry(pitch) Rx(roll)`.
///
/// Pitch is in `[-π/2, π/2]`, roll and yaw in `(-π, π]`. At pitch = ±π/2 (gimbal lock)
/// roll and yaw are not separable; the split returned puts all of it in yaw
/// (roll = 0) so the result is still a valid factorisation of `R`.
#[must_use]
pub fn euler_from_rotation(r: &Matrix3) -> (Real, Real, Real) {
    let horizontal = r[(0, 0)].hypot(r[(1, 0)]);
    let pitch = (-r[(2, 0)]).atan2(horizontal);
    if horizontal > 1e-12 {
        let roll = r[(2, 1)].atan2(r[(2, 2)]);
        let yaw = r[(1, 0)].atan2(r[(0, 0)]);
        (roll, pitch, yaw)
    } else {
        // cos(pitch) = 0: R = Rz(yaw ∓ roll)·Ry(±π/2); take roll = 0.
        let yaw = (-r[(0, 1)]).atan2(r[(1, 1)]);
        (0.0, pitch, yaw)
    }
}

/// The rotation by the vector `phi` (axis times angle, radians): the exponential map of SO(3),
/// `exp([φ]×) = I + (sin θ / θ) K + ((1 - cos θ) / θ²) K²` with `K = [φ]×`, `θ = |φ|`
/// (Rodrigues), using the series of both coefficients below θ = 1e-4 where the closed forms
/// lose digits. It agrees with nalgebra's `Rotation3::new` to rounding and is cheaper in the
/// forward-kinematics loop.
#[inline]
#[must_use]
pub fn rotation_from_vector(phi: &Vector3) -> Matrix3 {
    let theta2 = phi.norm_squared();
    let (a, b) = if theta2 < 1e-8 {
        (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0)
    } else {
        let theta = theta2.sqrt();
        let (s, c) = libm::sincos(theta);
        (s / theta, (1.0 - c) / theta2)
    };
    let k = phi.cross_matrix();
    Matrix3::identity() + k * a + k * k * b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rodrigues_matches_nalgebra() {
        for phi in [
            Vector3::new(0.3, -1.2, 2.0),
            Vector3::new(1e-5, 2e-5, -3e-6),
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(3.0, 0.1, 0.0),
        ] {
            let ours = rotation_from_vector(&phi);
            let theirs = *Rotation3::new(phi).matrix();
            assert!(
                (ours - theirs).amax() < 1e-15,
                "{phi}: {}",
                (ours - theirs).amax()
            );
        }
    }

    #[test]
    fn euler_round_trip() {
        for (r, p, y) in [
            (0.1, -0.2, 0.3),
            (-3.0, 1.2, 2.9),
            (0.0, std::f64::consts::FRAC_PI_2, 0.4),
        ] {
            let m = rotation_from_euler(r, p, y);
            let (r2, p2, y2) = euler_from_rotation(&m);
            assert!((rotation_from_euler(r2, p2, y2) - m).amax() < 1e-12);
        }
    }
}
