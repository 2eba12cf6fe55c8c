//! The batch IK in SIMD lanes against the scalar closed form, pose by pose: every output, on
//! the default machine and on an explicit one with every optional limit and reading offsets,
//! with rows the lanes hand to the scalar path (not finite, huge angles, overflow) and group
//! sizes that leave a partial group.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use trislide::geometry::{ExplicitGeometry, Limits};
use trislide::kinematics::rows::{IkRowsOut, RowProblem, inverse_kinematics_rows};
use trislide::kinematics::segment_distance;
use trislide::{Error, JointVector, Platform, Pose, inverse_kinematics};

struct Rows {
    joints: Vec<f64>,
    tilt: Vec<f64>,
    cone: Vec<f64>,
    margin: Vec<f64>,
    reachable: Vec<bool>,
    problems: Vec<(usize, RowProblem)>,
}

fn solve(machine: &Platform, poses: &[f64]) -> Rows {
    let n = poses.len() / 6;
    // Filled with a value the call must overwrite.
    let mut rows = Rows {
        joints: vec![-7.0; 6 * n],
        tilt: vec![-7.0; 3 * n],
        cone: vec![-7.0; 3 * n],
        margin: vec![-7.0; 6 * n],
        reachable: vec![true; n],
        problems: Vec::new(),
    };
    rows.problems = inverse_kinematics_rows(
        machine,
        poses,
        IkRowsOut {
            joints_mm: &mut rows.joints,
            tilt_deg: &mut rows.tilt,
            cone_deg: &mut rows.cone,
            margin_mm: &mut rows.margin,
            reachable: &mut rows.reachable,
        },
    )
    .unwrap();
    rows
}

/// Every row of `rows` against `inverse_kinematics` of the same pose: values to rounding,
/// reachability equal unless some value lies within rounding of its limit, the problems
/// exactly the rows not reachable.
fn check_against_scalar(machine: &Platform, poses: &[f64], rows: &Rows) {
    let mut expected_problems = Vec::new();
    for (k, pose) in poses.chunks_exact(6).enumerate() {
        let mm_deg: [f64; 6] = pose.try_into().unwrap();
        match inverse_kinematics(machine, &Pose::from_mm_deg(mm_deg)) {
            Ok(ik) => {
                let close = |got: f64, want: f64, what: &str| {
                    assert!(
                        (got - want).abs() <= 1e-9,
                        "row {k} {what}: lanes {got}, scalar {want}"
                    );
                };
                for (j, want) in ik.joints.to_mm().iter().enumerate() {
                    close(rows.joints[6 * k + j], *want, "joint");
                }
                for i in 0..3 {
                    close(rows.tilt[3 * k + i], ik.legs[i].tilt().to_degrees(), "tilt");
                    close(
                        rows.cone[3 * k + i],
                        ik.legs[i].cone_angle().to_degrees(),
                        "cone",
                    );
                    close(
                        rows.margin[6 * k + i],
                        ik.slide_margin[i] * 1e3,
                        "slide margin",
                    );
                    close(
                        rows.margin[6 * k + 3 + i],
                        ik.leg_margin[i] * 1e3,
                        "leg margin",
                    );
                }
                let near_a_limit = ik.violations.iter().any(|v| v.excess().abs() < 1e-12)
                    || ik
                        .slide_margin
                        .iter()
                        .chain(&ik.leg_margin)
                        .any(|m| m.abs() < 1e-12);
                if !near_a_limit {
                    assert_eq!(rows.reachable[k], ik.is_reachable(), "row {k} {mm_deg:?}");
                }
                if !rows.reachable[k] {
                    expected_problems.push(k);
                }
            }
            Err(e) => {
                assert!(!rows.reachable[k]);
                assert!(rows.joints[6 * k..6 * k + 6].iter().all(|v| v.is_nan()));
                assert!(rows.tilt[3 * k..3 * k + 3].iter().all(|v| v.is_nan()));
                let found = rows.problems.iter().find(|(r, _)| *r == k);
                assert!(
                    matches!(found, Some((_, RowProblem::Invalid(got))) if *got == e),
                    "row {k}: {found:?}, scalar {e}"
                );
                expected_problems.push(k);
            }
        }
    }
    let rows_with_problems: Vec<usize> = rows.problems.iter().map(|(r, _)| *r).collect();
    assert_eq!(rows_with_problems, expected_problems);
}

/// `n` poses in a box wider than the workspace: about a third of them unreachable.
fn random_rows(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let half = [120.0, 100.0, 80.0, 17.0, 17.0, 29.0];
    (0..6 * n)
        .map(|k| rng.random_range(-half[k % 6]..half[k % 6]))
        .collect()
}

#[test]
fn the_default_machine_matches_the_scalar_ik_row_by_row() {
    let machine = Platform::paper_optimum();
    // 4001 rows: a partial group at the end.
    let poses = random_rows(4001, 3);
    let rows = solve(&machine, &poses);
    check_against_scalar(&machine, &poses, &rows);
    let reachable = rows.reachable.iter().filter(|r| **r).count();
    assert!(reachable > 1000 && reachable < 3900, "{reachable}");
}

#[test]
fn every_optional_limit_and_the_reading_offsets_are_kept() {
    let geometry = ExplicitGeometry {
        slideway_starts: [
            Vector3::new(0.36, -0.12, 0.01),
            Vector3::new(-0.30, -0.20, -0.02),
            Vector3::new(-0.10, 0.40, 0.0),
        ],
        slideway_ends: [
            Vector3::new(0.31, 0.15, 0.0),
            Vector3::new(-0.05, -0.40, 0.03),
            Vector3::new(-0.38, 0.20, 0.01),
        ],
        platform_joints: [
            Vector3::new(0.21, 0.01, 0.0),
            Vector3::new(-0.09, -0.18, 0.01),
            Vector3::new(-0.11, 0.17, -0.01),
        ],
        home_height: 0.55,
        leg_min_length: 0.40,
        leg_stroke: 0.34,
    };
    // A clearance that nine in ten of the sample's poses keep: a quantile of their legs' least
    // distances on the machine without it.
    let poses = random_rows(3003, 5);
    let free = Platform::from_explicit("skewed", geometry, Limits::default()).unwrap();
    let mut least: Vec<f64> = poses
        .chunks_exact(6)
        .map(|pose| {
            let legs = inverse_kinematics(&free, &Pose::from_mm_deg(pose.try_into().unwrap()))
                .unwrap()
                .legs;
            [(0, 1), (1, 2), (0, 2)]
                .iter()
                .map(|&(i, j)| {
                    segment_distance(
                        legs[i].carriage,
                        legs[i].joint,
                        legs[j].carriage,
                        legs[j].joint,
                    )
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    least.sort_by(f64::total_cmp);
    let limits = Limits {
        spherical_joint_cone: Some(12f64.to_radians()),
        leg_tilt_range: Some([-35f64.to_radians(), 8f64.to_radians()]),
        leg_clearance: Some(least[least.len() / 10]),
    };
    let machine = Platform::from_explicit("skewed", geometry, limits)
        .unwrap()
        .with_reading_offsets(JointVector {
            slide: [0.002, -0.001, 0.0005],
            leg: [-0.003, 0.0015, 0.001],
        })
        .unwrap();
    let rows = solve(&machine, &poses);
    check_against_scalar(&machine, &poses, &rows);
    // Each optional limit is what makes some row unreachable (the rows are checked above;
    // here, that the sample reaches every kind of limit).
    let mut kinds = std::collections::BTreeSet::new();
    for (k, _) in &rows.problems {
        let mm_deg: [f64; 6] = poses[6 * k..6 * k + 6].try_into().unwrap();
        let ik = inverse_kinematics(&machine, &Pose::from_mm_deg(mm_deg)).unwrap();
        kinds.extend(ik.violations.iter().map(|v| format!("{:?}", v.limit)));
    }
    for kind in ["SphericalCone", "TiltMin", "Clearance"] {
        assert!(kinds.contains(kind), "no row violates {kind}: {kinds:?}");
    }
}

#[test]
fn rows_the_lanes_cannot_take_are_the_scalar_paths() {
    let machine = Platform::paper_optimum();
    let mut poses = random_rows(11, 9);
    // Row 1: not finite; row 5: an angle beyond the lanes' range; row 9: so far out that the
    // joint values overflow.
    poses[6 + 2] = f64::NAN;
    poses[5 * 6 + 3] = 3.0e7;
    poses[9 * 6] = 1e308;
    poses[9 * 6 + 1] = 1e308;
    let rows = solve(&machine, &poses);
    check_against_scalar(&machine, &poses, &rows);
    assert!(matches!(
        rows.problems.iter().find(|(r, _)| *r == 1),
        Some((_, RowProblem::Invalid(Error::InvalidInput { .. })))
    ));
    assert!(
        rows.problems
            .iter()
            .any(|(r, p)| *r == 9 && matches!(p, RowProblem::Invalid(_)))
    );
}

#[test]
fn buffers_of_the_wrong_size_are_refused() {
    let machine = Platform::paper_optimum();
    // Two rows' buffers, the margins' `margins` long; the rows' reachability when taken.
    let call = |poses: &[f64], margins: usize| {
        let (mut joints, mut margin) = (vec![0.0; 12], vec![0.0; margins]);
        let (mut tilt, mut cone) = (vec![0.0; 6], vec![0.0; 6]);
        let mut reachable = vec![false; 2];
        let out = IkRowsOut {
            joints_mm: &mut joints,
            tilt_deg: &mut tilt,
            cone_deg: &mut cone,
            margin_mm: &mut margin,
            reachable: &mut reachable,
        };
        inverse_kinematics_rows(&machine, poses, out).map(|problems| (problems, reachable))
    };
    let error = call(&[0.0; 12], 11).unwrap_err().to_string();
    assert!(error.contains("margin_mm"), "{error}");
    let error = call(&[0.0; 13], 12).unwrap_err().to_string();
    assert!(error.contains("rows of 6"), "{error}");
    let (problems, reachable) = call(&[0.0; 12], 12).unwrap();
    assert!(problems.is_empty());
    assert_eq!(reachable, [true, true]);
}
