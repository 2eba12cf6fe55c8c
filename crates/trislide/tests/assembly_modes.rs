//! Every assembly mode: the pose a joint vector came from is always among them, and each one
//! satisfies the constraints.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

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

/// The nearest solution to `pose` of its own joint vector, and how far it is.
fn nearest(machine: &Platform, pose: &Pose) -> (usize, f64) {
    let q = joint_vector(machine, pose).unwrap();
    let modes = assembly_modes(machine, &q, pose).unwrap();
    let (a, b) = (modes[0].pose.to_array(), pose.to_array());
    let d = (0..6).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max);
    for m in &modes {
        assert!(m.residual < 1e-9);
    }
    (modes.len(), d)
}

/// A tilt of exactly 180° (the leg hangs straight down from its carriage) is the root at
/// infinity of the half-angle substitution: for leg 1 the degree-16 coefficient vanishes,
/// for legs 2 and 3 a quadratic's leading coefficient does. The pose is still found.
#[test]
fn a_leg_hanging_straight_down_is_found() {
    let machine = Platform::paper_optimum();
    for leg in 0..3 {
        // Joint `leg` directly under the centre of its slideway, 0.5 m below it.
        let n = trislide::geometry::radial_direction(leg) * 0.15;
        let pose = Pose::new(n.x, n.y, -0.55 - 0.5, 0.0, 0.0, 0.0);
        let ik = inverse_kinematics(&machine, &pose).unwrap();
        assert!((ik.legs[leg].tilt().abs() - std::f64::consts::PI).abs() < 1e-12);
        let (count, d) = nearest(&machine, &pose);
        assert!(d < 1e-9, "leg {}: {d} ({count} modes)", leg + 1);
    }
}

/// A machine whose slideways 1 and 2 are parallel (their circles lie in parallel planes with
/// parallel axes): a special structure of the side equations, still solved.
#[test]
fn parallel_slideways_are_solved() {
    use nalgebra::Vector3;
    let geometry = trislide::geometry::ExplicitGeometry {
        slideway_starts: [
            Vector3::new(0.35, -0.135, 0.0),
            Vector3::new(-0.35, -0.135, 0.0),
            Vector3::new(-0.135, -0.35, 0.0),
        ],
        slideway_ends: [
            Vector3::new(0.35, 0.135, 0.0),
            Vector3::new(-0.35, 0.135, 0.0),
            Vector3::new(0.135, -0.35, 0.0),
        ],
        platform_joints: [
            Vector3::new(0.2, 0.0, 0.0),
            Vector3::new(-0.2, 0.0, 0.0),
            Vector3::new(0.0, -0.2, 0.0),
        ],
        home_height: 0.55,
        leg_min_length: 0.405,
        leg_stroke: 0.33,
    };
    let machine = Platform::from_explicit("parallel", geometry, Default::default()).unwrap();
    for k in 0..40 {
        let f = f64::from(k);
        let pose = Pose::new(
            0.05 * (f * 0.37).sin(),
            0.08 * (f * 0.71).sin(),
            0.06 * (f * 1.3).sin(),
            0.2 * (f * 0.53).sin(),
            0.2 * (f * 0.91).sin(),
            0.3 * (f * 0.23).sin(),
        );
        let (count, d) = nearest(&machine, &pose);
        assert!(d < 1e-9, "pose {k}: {d} ({count} modes)");
    }
}

/// Three slideways on one line: every circle has the same axis, the platform can turn about
/// it, and no finite set of poses exists. That is said, not solved wrongly.
#[test]
fn coaxial_circles_are_an_error_that_says_why() {
    use nalgebra::Vector3;
    let geometry = trislide::geometry::ExplicitGeometry {
        slideway_starts: [
            Vector3::new(0.2, 0.0, 0.0),
            Vector3::new(-0.135, 0.0, 0.0),
            Vector3::new(-0.5, 0.0, 0.0),
        ],
        slideway_ends: [
            Vector3::new(0.5, 0.0, 0.0),
            Vector3::new(0.135, 0.0, 0.0),
            Vector3::new(-0.2, 0.0, 0.0),
        ],
        platform_joints: [
            Vector3::new(0.35, 0.1, 0.0),
            Vector3::new(0.0, -0.1, 0.0),
            Vector3::new(-0.35, 0.05, 0.0),
        ],
        home_height: 0.55,
        leg_min_length: 0.4,
        leg_stroke: 0.33,
    };
    let machine = Platform::from_explicit("coaxial", geometry, Default::default()).unwrap();
    let q = joint_vector(&machine, &Pose::HOME).unwrap();
    let error = assembly_modes(&machine, &q, &Pose::HOME)
        .unwrap_err()
        .to_string();
    assert!(error.contains("does not fix the pose"), "{error}");
}

#[test]
fn no_real_solution_says_so() {
    let machine = Platform::paper_optimum();
    // Legs of 10 mm cannot reach a platform 346 mm across from slideways 700 mm apart.
    let q = JointVector::from_array([0.135, 0.135, 0.135, 0.01, 0.01, 0.01]);
    let error = assembly_modes(&machine, &q, &Pose::HOME)
        .unwrap_err()
        .to_string();
    assert!(error.contains("no real solution"), "{error}");
}

/// Flat in the slideways' plane, the platform is at a parallel singularity where it meets
/// its own mirror image: a double root, returned once.
#[test]
fn a_singular_pose_is_found_and_an_odd_count_is_explained() {
    use trislide::assembly_modes::{OddCount, odd_count_reason};
    let machine = Platform::paper_optimum();
    let flat = Pose::new(0.0, 0.0, -0.55, 0.0, 0.0, 0.0);
    let q = joint_vector(&machine, &flat).unwrap();
    let modes = assembly_modes(&machine, &q, &flat).unwrap();
    let d = (0..6)
        .map(|k| (modes[0].pose.to_array()[k] - flat.to_array()[k]).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-6, "{d}");
    // The mirror pair has merged into one solution: the count is odd, and the reason names it.
    assert_eq!(modes.len() % 2, 1, "{} modes", modes.len());
    let reason = odd_count_reason(&machine, &modes).unwrap();
    assert!(
        matches!(reason, Some(OddCount::SingularMode { index: 0, inverse_condition }) if inverse_condition < 1e-6),
        "{reason:?}"
    );
    // Home has an even count, so no reason.
    let q = joint_vector(&machine, &Pose::HOME).unwrap();
    let modes = assembly_modes(&machine, &q, &Pose::HOME).unwrap();
    assert_eq!(odd_count_reason(&machine, &modes).unwrap(), None);
}

/// The joint points `(P1, P2, P3)` of every solution a dense scan finds, independently of
/// the resultant: leg 1's tilt stepped over the whole turn; at each step the tilts of legs 2
/// and 3 that keep their sides to joint 1 in closed form (`A cos θ + B sin θ = C`, two
/// branches each); a solution where the third side's error changes sign along a branch,
/// refined by bisection.
fn scanned_solutions(machine: &Platform, q: &JointVector) -> Vec<[nalgebra::Vector3<f64>; 3]> {
    use nalgebra::Vector3;
    let s = machine.slideways();
    let p = machine.platform_joints();
    let geometric = q.to_vector() - machine.reading_offsets().to_vector();
    let centre: [Vector3<f64>; 3] = std::array::from_fn(|i| s[i].point_at(geometric[i]));
    let length: [f64; 3] = std::array::from_fn(|i| geometric[3 + i]);
    let point = |i: usize, theta: f64| {
        centre[i] + (s[i].upright * theta.cos() + s[i].tilt_reference * theta.sin()) * length[i]
    };
    let side = |i: usize, j: usize| (p[i] - p[j]).norm();
    // Leg j's tilt on branch `sign` keeping |P1 - Pj| at its side, if there is one.
    let follow = |p1: &Vector3<f64>, j: usize, sign: f64| -> Option<f64> {
        let e = p1 - centre[j];
        let a = 2.0 * length[j] * e.dot(&s[j].upright);
        let b = 2.0 * length[j] * e.dot(&s[j].tilt_reference);
        let c = e.norm_squared() + length[j] * length[j] - side(0, j).powi(2);
        let r = a.hypot(b);
        (c.abs() <= r).then(|| b.atan2(a) + sign * (c / r).acos())
    };
    let points = |theta1: f64, branch: (f64, f64)| {
        let p1 = point(0, theta1);
        let t2 = follow(&p1, 1, branch.0)?;
        let t3 = follow(&p1, 2, branch.1)?;
        Some([p1, point(1, t2), point(2, t3)])
    };
    let error = |pts: &[Vector3<f64>; 3]| (pts[1] - pts[2]).norm_squared() - side(1, 2).powi(2);
    let steps = 20_000;
    let mut found = Vec::new();
    for branch in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let at = |k: usize| -std::f64::consts::PI + std::f64::consts::TAU * k as f64 / steps as f64;
        for k in 0..steps {
            let (lo, hi) = (at(k), at(k + 1));
            let (Some(a), Some(b)) = (points(lo, branch), points(hi, branch)) else {
                continue;
            };
            if error(&a).signum() == error(&b).signum() {
                continue;
            }
            let (mut lo, mut hi, lo_sign) = (lo, hi, error(&a).signum());
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                match points(mid, branch) {
                    Some(m) if error(&m).signum() == lo_sign => lo = mid,
                    Some(_) => hi = mid,
                    None => break,
                }
            }
            if let Some(pts) = points(0.5 * (lo + hi), branch) {
                found.push(pts);
            }
        }
    }
    found
}

/// Every solution a dense scan of leg 1's tilt finds is among the assembly modes (their joint
/// points within 1 µm), over the kinematics box and the ±50 mm/° box, and at home.
#[test]
fn every_mode_a_dense_scan_finds_is_found() {
    use rand::{Rng, SeedableRng};
    let machine = Platform::paper_optimum();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let mut poses = vec![Pose::HOME];
    while poses.len() < 41 {
        let (lin, ang) = if poses.len() % 2 == 0 {
            ([0.12, 0.10, 0.08], 0.3)
        } else {
            ([0.05; 3], 50f64.to_radians())
        };
        let pose = Pose::new(
            rng.random_range(-lin[0]..lin[0]),
            rng.random_range(-lin[1]..lin[1]),
            rng.random_range(-lin[2]..lin[2]),
            rng.random_range(-ang..ang),
            rng.random_range(-ang..ang),
            rng.random_range(-ang..ang),
        );
        if joint_vector(&machine, &pose).is_ok() {
            poses.push(pose);
        }
    }
    let (mut scanned, mut modes_found) = (0, 0);
    for pose in &poses {
        let q = joint_vector(&machine, pose).unwrap();
        let modes = assembly_modes(&machine, &q, pose).unwrap();
        let joints: Vec<_> = modes
            .iter()
            .map(|m| {
                inverse_kinematics(&machine, &m.pose)
                    .unwrap()
                    .legs
                    .map(|l| l.joint)
            })
            .collect();
        let scan = scanned_solutions(&machine, &q);
        for pts in &scan {
            let matched = joints
                .iter()
                .any(|j| (0..3).all(|i| (j[i] - pts[i]).norm() < 1e-6));
            assert!(
                matched,
                "{pose:?}: a scanned solution {pts:?} is not among the {} modes",
                modes.len()
            );
        }
        scanned += scan.len();
        modes_found += modes.len();
    }
    // The scan misses only solutions closer than its step or at a branch's end.
    assert!(
        scanned as f64 >= 0.97 * modes_found as f64,
        "{scanned} scanned, {modes_found} found"
    );
}
