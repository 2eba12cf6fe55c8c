//! Property tests: FK of IK, the Jacobian against finite differences, the Euler-rate map
//! against differentiation of R.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use proptest::prelude::*;
use trislide::math::{Matrix3, Vector3, rotation_from_euler};
use trislide::{
    JointVector, Platform, Pose, Twist, euler_rates_to_angular_velocity, forward_kinematics,
    forward_kinematics_from_home, forward_velocity, inverse_kinematics, inverse_velocity, jacobian,
    joint_vector, leg_tilt_rates,
};

/// Random poses within the default machine's reach: ±150 mm in x, ±130 in y, ±100 in z,
/// ±25° roll and pitch, ±40° yaw; kept when reachable.
fn reachable_pose() -> impl Strategy<Value = Pose> {
    (
        -0.15..0.15f64,
        -0.13..0.13f64,
        -0.10..0.10f64,
        -0.44..0.44f64,
        -0.44..0.44f64,
        -0.7..0.7f64,
    )
        .prop_map(|(x, y, z, r, p, w)| Pose::new(x, y, z, r, p, w))
        .prop_filter("reachable", |pose| {
            inverse_kinematics(&Platform::paper_optimum(), pose)
                .map(|ik| ik.is_reachable())
                .unwrap_or(false)
        })
}

fn assert_pose_close(a: &Pose, b: &Pose, tol_mm: f64, tol_deg: f64) {
    let a = a.to_mm_deg();
    let b = b.to_mm_deg();
    for k in 0..3 {
        assert!((a[k] - b[k]).abs() <= tol_mm, "axis {k}: {a:?} vs {b:?}");
    }
    for k in 3..6 {
        assert!((a[k] - b[k]).abs() <= tol_deg, "axis {k}: {a:?} vs {b:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// FK(IK(pose)) = pose to 1e-9 mm and 1e-9 degree, started from home.
    #[test]
    fn fk_of_ik_from_home(pose in reachable_pose()) {
        let machine = Platform::paper_optimum();
        let q = joint_vector(&machine, &pose).unwrap();
        let fk = forward_kinematics_from_home(&machine, &q).unwrap();
        assert_pose_close(&fk.pose, &pose, 1e-9, 1e-9);
        prop_assert!(fk.residual < 1e-12);
    }

    /// FK(IK(pose)) = pose from a guess a few millimetres and degrees away.
    #[test]
    fn fk_of_ik_from_nearby_guess(
        pose in reachable_pose(),
        offset in prop::array::uniform6(-0.05..0.05f64),
    ) {
        let machine = Platform::paper_optimum();
        let q = joint_vector(&machine, &pose).unwrap();
        let guess = Pose::from_array(std::array::from_fn(|k| pose.to_array()[k] + offset[k]));
        let fk = forward_kinematics(&machine, &q, &guess).unwrap();
        assert_pose_close(&fk.pose, &pose, 1e-9, 1e-9);
    }

    /// The fast joint-vector path and the full IK agree exactly.
    #[test]
    fn joint_vector_matches_full_ik(pose in reachable_pose()) {
        let machine = Platform::paper_optimum();
        let a = joint_vector(&machine, &pose).unwrap();
        let b = inverse_kinematics(&machine, &pose).unwrap().joints;
        for k in 0..6 {
            prop_assert!((a.to_array()[k] - b.to_array()[k]).abs() < 1e-15);
        }
    }

    /// Column k of J is the central difference of IK along twist direction k: translate by
    /// ±h along axis k, or rotate by ±h about base axis k (R ← exp(±h e_k) R).
    #[test]
    fn jacobian_equals_finite_differences(pose in reachable_pose()) {
        let machine = Platform::paper_optimum();
        let j = jacobian(&machine, &pose).unwrap();
        let base = trislide::Placement::from_pose(&pose, machine.home_height());
        let h = 1e-6;
        for k in 0..6 {
            let shifted = |sign: f64| {
                let mut p = base;
                let mut e = Vector3::zeros();
                e[k % 3] = sign * h;
                if k < 3 {
                    p.origin += e;
                } else {
                    p.rotation = trislide::math::rotation_from_vector(&e) * p.rotation;
                }
                trislide::inverse_kinematics_at(&machine, &p).unwrap().joints.to_vector()
            };
            let column = (shifted(1.0) - shifted(-1.0)) / (2.0 * h);
            for r in 0..6 {
                prop_assert!((column[r] - j[(r, k)]).abs() < 1e-7,
                    "J[{r},{k}] = {} vs {}", j[(r, k)], column[r]);
            }
        }
    }

    /// The Euler-rate map (eq. 13, taken to {B}) against differentiating R(t):
    /// [ω]× = Ṙ Rᵀ, with Ṙ by central differences.
    #[test]
    fn euler_rate_map_against_differentiation_of_r(
        angles in prop::array::uniform3(-1.4..1.4f64),
        rates in prop::array::uniform3(-2.0..2.0f64),
    ) {
        let pose = Pose::new(0.0, 0.0, 0.0, angles[0], angles[1], angles[2]);
        let h = 1e-6;
        let r_at = |t: f64| rotation_from_euler(
            angles[0] + rates[0] * t, angles[1] + rates[1] * t, angles[2] + rates[2] * t);
        let r_dot: Matrix3 = (r_at(h) - r_at(-h)) / (2.0 * h);
        let skew = r_dot * r_at(0.0).transpose();
        let expected = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
        let omega = euler_rates_to_angular_velocity(&pose, &Vector3::from(rates));
        prop_assert!((omega - expected).amax() < 1e-8, "{omega} vs {expected}");
        // and back again
        let back = trislide::angular_velocity_to_euler_rates(&pose, &omega).unwrap();
        prop_assert!((back - Vector3::from(rates)).amax() < 1e-9);
    }

    /// Forward velocity inverts inverse velocity; tilt rates match differentiated tilts.
    #[test]
    fn velocities_round_trip(pose in reachable_pose(), v in prop::array::uniform6(-1.0..1.0f64)) {
        let machine = Platform::paper_optimum();
        let twist = Twist {
            linear: Vector3::new(v[0], v[1], v[2]),
            angular: Vector3::new(v[3], v[4], v[5]),
        };
        let rates: JointVector = inverse_velocity(&machine, &pose, &twist).unwrap();
        let back = forward_velocity(&machine, &pose, &rates).unwrap();
        prop_assert!((back.to_vector() - twist.to_vector()).amax() < 1e-9);

        let tilt_rates = leg_tilt_rates(&machine, &pose, &twist).unwrap();
        let base = trislide::Placement::from_pose(&pose, machine.home_height());
        let h = 1e-6;
        let tilt_at = |t: f64| {
            let mut p = base;
            p.origin += twist.linear * t;
            p.rotation = trislide::math::rotation_from_vector(&(twist.angular * t)) * p.rotation;
            trislide::inverse_kinematics_at(&machine, &p).unwrap().legs.map(|l| l.tilt())
        };
        let (plus, minus) = (tilt_at(h), tilt_at(-h));
        for i in 0..3 {
            prop_assert!(((plus[i] - minus[i]) / (2.0 * h) - tilt_rates[i]).abs() < 1e-6);
        }
    }
}
