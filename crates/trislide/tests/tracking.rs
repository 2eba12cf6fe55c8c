//! Forward kinematics along a trajectory stays on its branch, and says when it may not.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use trislide::tracking::{BranchWarning, TrackOptions, Tracker};
use trislide::{Platform, Pose, joint_vector};

fn same(a: &Pose, b: &Pose) -> bool {
    let (a, b) = (a.to_array(), b.to_array());
    (0..6).all(|k| (a[k] - b[k]).abs() < 1e-9)
}

/// A smooth 1 kHz trajectory inside the workspace: every sample is the pose it came from,
/// with no warning.
#[test]
fn a_smooth_trajectory_is_followed_without_warnings() {
    let machine = Platform::paper_optimum();
    let mut tracker = Tracker::new(&machine, Pose::HOME, TrackOptions::default());
    for k in 0..2000 {
        let t = f64::from(k) * 1e-3;
        let w = |f: f64| (std::f64::consts::TAU * f * t).sin();
        let pose = Pose::new(
            0.1 * w(0.5),
            0.08 * w(0.7),
            0.08 * w(1.1),
            0.2 * w(0.9),
            0.15 * w(1.3),
            0.3 * w(0.6),
        );
        let q = joint_vector(&machine, &pose).unwrap();
        let tracked = tracker.step(&q).unwrap();
        assert!(same(&tracked.fk.pose, &pose), "sample {k}");
        assert!(
            tracked.warnings.is_empty(),
            "sample {k}: {:?}",
            tracked.warnings
        );
        assert_eq!(tracked.det_sign, -1, "sample {k}: the branch of home");
    }
}

/// The platform is lowered through the slideways' plane, where it meets its mirror image (a
/// parallel singularity). Below it the joints retrace their path, so the joints alone cannot
/// tell the two branches apart: the tracker must say so there, and never change branch or
/// part from the true motion silently.
#[test]
fn passing_a_singularity_is_never_silent() {
    let machine = Platform::paper_optimum();
    let poses: Vec<Pose> = (0..=300)
        .map(|k| Pose::new(0.01, -0.005, -0.40 - f64::from(k) * 1e-3, 0.02, -0.01, 0.05))
        .collect();
    let mut tracker = Tracker::new(&machine, poses[0], TrackOptions::default());
    let mut warned_near = Vec::new();
    let mut on_truth = true;
    let mut previous_sign = None;
    for (k, pose) in poses.iter().enumerate() {
        let q = joint_vector(&machine, pose).unwrap();
        let Ok(tracked) = tracker.step(&q) else {
            // Newton may fail right at the singularity; that is said too (an error).
            continue;
        };
        let near = tracked
            .warnings
            .iter()
            .any(|w| matches!(w, BranchWarning::NearSingular { .. }));
        if near {
            warned_near.push(pose.z);
        }
        if let Some(sign) = previous_sign
            && sign != tracked.det_sign
        {
            assert!(
                tracked
                    .warnings
                    .iter()
                    .any(|w| matches!(w, BranchWarning::BranchChanged { .. })),
                "sample {k}: silent branch change"
            );
        }
        previous_sign = Some(tracked.det_sign);
        let now_on_truth = same(&tracked.fk.pose, pose);
        if on_truth && !now_on_truth {
            // Parting from the true motion happens only where a warning was just given.
            assert!(
                !tracked.warnings.is_empty()
                    || warned_near
                        .last()
                        .is_some_and(|z| (z - pose.z).abs() < 0.005),
                "sample {k} (z {}): parted from the true motion silently",
                pose.z
            );
        }
        if pose.z > -0.52 {
            assert!(now_on_truth, "sample {k} far from the singularity");
            assert!(
                tracked.warnings.is_empty(),
                "sample {k}: {:?}",
                tracked.warnings
            );
        }
        on_truth = now_on_truth;
    }
    // The warnings come where the singularity is (z = -0.55 at zero tilt; these small tilts
    // move it by a few mm).
    assert!(!warned_near.is_empty());
    assert!(
        warned_near.iter().all(|z| (z + 0.55).abs() < 0.03),
        "{warned_near:?}"
    );
    assert!(
        warned_near.iter().any(|z| (z + 0.55).abs() < 0.005),
        "{warned_near:?}"
    );
}

/// The tracker's inverse condition number is the 1-norm one of the scaled Jacobian, and the
/// 1-norm and 2-norm ones agree within the factor n = 6 that norm equivalence allows.
#[test]
fn inverse_condition_agrees_with_its_definitions() {
    use trislide::singularity::singularity;
    use trislide::tracking::inverse_condition_1;
    let machine = Platform::paper_optimum();
    let r = machine.platform_radius();
    for pose in [
        Pose::HOME,
        Pose::new(0.1, -0.05, 0.08, 0.2, -0.3, 0.5),
        Pose::new(0.0, 0.0, -0.5, 0.0, 0.0, 0.0),
    ] {
        let q = joint_vector(&machine, &pose).unwrap();
        let mut tracker = Tracker::new(&machine, pose, TrackOptions::default());
        let tracked = tracker.step(&q).unwrap();
        let j = trislide::jacobian(&machine, &pose).unwrap();
        let scaled =
            nalgebra::Matrix6::from_fn(|row, c| if c < 3 { j[(row, c)] } else { j[(row, c)] / r });
        let direct = inverse_condition_1(&scaled);
        assert!(
            (tracked.inverse_condition - direct).abs() < 1e-12 * direct,
            "{pose:?}"
        );
        let two = singularity(&machine, &pose).unwrap().inverse_condition;
        assert!(
            direct <= two * 1.000_001 * 6.0 && direct >= two / 6.0 / 1.000_001,
            "{direct} vs {two}"
        );
    }
}
