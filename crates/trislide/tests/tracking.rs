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

/// Whether the straight path of the pose coordinates from home to `pose` keeps the sign of
/// `det J` at home (sampled at 64 points): `pose` is on home's side of every parallel
/// singularity along it.
fn on_homes_side(machine: &Platform, pose: &Pose) -> bool {
    let home = trislide::jacobian(machine, &Pose::HOME)
        .unwrap()
        .determinant()
        .signum();
    let v = pose.to_array();
    (1..=64).all(|k| {
        let s = f64::from(k) / 64.0;
        let between = Pose::new(s * v[0], s * v[1], s * v[2], s * v[3], s * v[4], s * v[5]);
        trislide::jacobian(machine, &between).is_ok_and(|j| j.determinant().signum() == home)
    })
}

/// The README's ±50 mm/° box: every reachable pose's joint vector, solved from home in the
/// machine's own mode, comes back at that pose, or the pose itself lies beyond a parallel
/// singularity from home (its own joint vector's other solution is the machine's), or the
/// row is flagged. The plain Newton solve from home lands elsewhere on about 1.5 % of them.
#[test]
fn fk_from_home_keeps_to_the_machines_own_mode_or_says_so() {
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use trislide::{FkOptions, forward_kinematics_own_mode};
    let machine = Platform::paper_optimum();
    let mut rng = StdRng::seed_from_u64(50);
    let (mut reachable, mut elsewhere, mut flagged) = (0, 0, 0);
    for _ in 0..20_000 {
        let mm_deg: [f64; 6] = std::array::from_fn(|_| rng.random_range(-50.0..50.0));
        let pose = Pose::from_mm_deg(mm_deg);
        if !trislide::is_reachable(&machine, &pose) {
            continue;
        }
        reachable += 1;
        let q = joint_vector(&machine, &pose).unwrap();
        let solved = forward_kinematics_own_mode(&machine, &q, &FkOptions::default()).unwrap();
        let got = solved.fk.pose.to_mm_deg();
        if solved.other_mode {
            flagged += 1;
            continue;
        }
        assert_eq!(solved.det_sign, -1, "{mm_deg:?}: the sign of home");
        assert!(solved.fk.residual < 1e-12);
        if (0..6).any(|k| (got[k] - mm_deg[k]).abs() > 1e-3) {
            elsewhere += 1;
            assert!(
                !on_homes_side(&machine, &pose),
                "{mm_deg:?}, on home's side, came back as {got:?}"
            );
            assert!(on_homes_side(&machine, &solved.fk.pose), "{got:?}");
        }
    }
    assert!(reachable > 5_000, "{reachable}");
    assert!(elsewhere > 50, "{elsewhere} of {reachable}");
    assert!(flagged < 10, "{flagged} of {reachable}");
}

/// Joint vectors anywhere in their ranges: the solve from home either keeps to home's side of
/// the singularity all the way, or is retried from home and brought back, or says it is in
/// another mode; never an unflagged answer on the other side.
#[test]
fn a_solve_from_home_that_crosses_a_singularity_is_retried_or_flagged() {
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use trislide::{FkOptions, JointVector, forward_kinematics_own_mode};
    let machine = Platform::paper_optimum();
    let sign = |p: &Pose| {
        if trislide::jacobian(&machine, p).unwrap().determinant() >= 0.0 {
            1
        } else {
            -1
        }
    };
    let mut rng = StdRng::seed_from_u64(53);
    let (mut flagged, mut own) = (0, 0);
    for _ in 0..3_000 {
        let mm: [f64; 6] = std::array::from_fn(|k| {
            if k < 3 {
                rng.random_range(0.0..270.0)
            } else {
                rng.random_range(405.0..735.0)
            }
        });
        let q = JointVector::from_mm(mm);
        let Ok(solved) = forward_kinematics_own_mode(&machine, &q, &FkOptions::default()) else {
            continue;
        };
        if solved.other_mode {
            flagged += 1;
        } else {
            own += 1;
            assert_eq!(
                sign(&solved.fk.pose),
                -1,
                "{mm:?}: unflagged on the other side"
            );
        }
    }
    assert!(flagged > 50 && own > 1000, "{flagged} flagged, {own} own");
    // One whose plain solve from home crosses the singularity on the way, and whose
    // continuation from home keeps to home's side all the way.
    let q = JointVector::from_mm([
        248.60094318875738,
        186.76042398672973,
        267.76071697468495,
        565.1603466563097,
        408.85136607019734,
        726.7427815860633,
    ]);
    let solved = forward_kinematics_own_mode(&machine, &q, &FkOptions::default()).unwrap();
    assert!(solved.continued && !solved.other_mode, "{solved:?}");
    assert_eq!(sign(&solved.fk.pose), -1);
    assert!(solved.fk.residual < 1e-12);
}
