//! Every assembly mode: the pose a joint vector came from is always among them, and each one
//! satisfies the constraints.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use trislide::assembly_modes::assembly_modes;
use trislide::{JointVector, Platform, Pose, inverse_kinematics, joint_vector};

fn pose_strategy() -> impl Strategy<Value = Pose> {
    (
        -0.15..0.15f64,
        -0.13..0.13f64,
        -0.15..0.15f64,
        -0.6..0.6f64,
        -0.6..0.6f64,
        -0.7..0.7f64,
    )
        .prop_map(|(x, y, z, r, p, w)| Pose::new(x, y, z, r, p, w))
        .prop_filter("reachable", |p| {
            inverse_kinematics(&Platform::paper_optimum(), p).is_ok_and(|ik| ik.is_reachable())
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn the_original_pose_is_among_the_solutions(pose in pose_strategy()) {
        let machine = Platform::paper_optimum();
        let q = joint_vector(&machine, &pose).unwrap();
        let modes = assembly_modes(&machine, &q, &pose).unwrap();
        let first = modes[0].pose.to_array();
        let want = pose.to_array();
        for k in 0..6 {
            prop_assert!((first[k] - want[k]).abs() < 1e-9, "{:?} vs {:?} ({} modes)", first, want, modes.len());
        }
        for m in &modes {
            prop_assert!(m.residual < 1e-12);
            let qm = joint_vector(&machine, &m.pose).unwrap();
            for k in 0..6 {
                prop_assert!((qm.to_array()[k] - q.to_array()[k]).abs() < 1e-12);
            }
        }
    }
}

/// The home joint vector of the default machine has the most real solutions a 3-RPS-like
/// loop can have: 16. All are found, and each is a genuine, distinct solution.
#[test]
fn home_has_all_sixteen_modes_each_checked_by_newton() {
    let machine = Platform::paper_optimum();
    let q = joint_vector(&machine, &Pose::HOME).unwrap();
    let modes = assembly_modes(&machine, &q, &Pose::HOME).unwrap();
    assert_eq!(modes.len(), 16);
    // Mirror images: the platform reflected through the slideways' plane (z -> -2 Z_h - z).
    assert!(modes.iter().any(|m| (m.pose.z + 1.1).abs() < 1e-9));
    assert_eq!(modes.iter().filter(|m| m.det_sign > 0).count(), 8);
    assert!(modes[0].pose.to_array().iter().all(|v| v.abs() < 1e-9));
    // Each is a genuine solution: Newton started on it stays on it.
    for m in &modes {
        let fk = trislide::forward_kinematics(&machine, &q, &m.pose).unwrap();
        assert!(fk.iterations <= 2);
    }
}

#[test]
fn impossible_joints_are_an_error() {
    let machine = Platform::paper_optimum();
    let q = JointVector::from_array([0.135, 0.135, 0.135, 0.01, 0.01, 0.01]);
    assert!(assembly_modes(&machine, &q, &Pose::HOME).is_err());
    let q = JointVector::from_array([0.135, f64::NAN, 0.135, 0.5, 0.5, 0.5]);
    assert!(assembly_modes(&machine, &q, &Pose::HOME).is_err());
}
