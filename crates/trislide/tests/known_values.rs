//! Known values of the default machine from SPEC.md and the paper.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use trislide::math::{deg, mm};
use trislide::{
    ExplicitGeometry, LimitKind, Limits, Platform, Pose, SymmetricGeometry, inverse_kinematics,
};

const TOL: f64 = 1e-12;

/// At home every carriage is mid-travel (S/2 = 135 mm) and every leg is
/// sqrt(150² + 550²) ≈ 570.088 mm long; l ranges over [405.088, 735.088] mm.
#[test]
fn home_joint_values_of_the_default_machine() {
    let machine = Platform::paper_optimum();
    let ik = inverse_kinematics(&machine, &Pose::HOME).unwrap();
    let home_leg = (150.0f64 * 150.0 + 550.0 * 550.0).sqrt() / 1000.0;
    for i in 0..3 {
        assert!((ik.joints.slide[i] - 0.135).abs() < TOL, "d{}", i + 1);
        assert!((ik.joints.leg[i] - home_leg).abs() < TOL, "l{}", i + 1);
    }
    assert!((home_leg * 1000.0 - 570.088).abs() < 1e-3);
    let [lo, hi] = machine.leg_length_range();
    assert!((lo - (home_leg - 0.165)).abs() < TOL);
    assert!((hi - (home_leg + 0.165)).abs() < TOL);
    assert!((machine.platform_radius() - 0.200).abs() < TOL);
    assert!((machine.slideway_radius() - 0.350).abs() < TOL);
    assert!(ik.is_reachable());
}

/// The platform joints are the paper's P1 = (2ρ/3, 0, 0), P2 = (-ρ/3, -ρ/√3, 0),
/// P3 = (-ρ/3, ρ/√3, 0).
#[test]
fn platform_joints_are_the_papers() {
    let machine = Platform::paper_optimum();
    let rho = 0.300;
    let expected = [
        [2.0 * rho / 3.0, 0.0],
        [-rho / 3.0, -rho / 3f64.sqrt()],
        [-rho / 3.0, rho / 3f64.sqrt()],
    ];
    for (p, e) in machine.platform_joints().iter().zip(expected) {
        assert!((p.x - e[0]).abs() < TOL && (p.y - e[1]).abs() < TOL && p.z == 0.0);
    }
}

/// Moving along x alone, carriages 2 and 3 (slideways at 240° and 120°, direction
/// cos 30° off the x axis) reach the ends of their 270 mm travel at x = ±135/cos 30° =
/// ±155.885 mm; along y, carriage 1 reaches its end at ±135 mm.
#[test]
fn x_and_y_extremes_sit_on_the_slideway_limits() {
    let machine = Platform::paper_optimum();
    let x_max = 0.135 / deg(30.0).cos();
    assert!((x_max * 1000.0 - 155.885).abs() < 1e-3);
    for sign in [1.0, -1.0] {
        let at = inverse_kinematics(&machine, &Pose::new(sign * x_max, 0.0, 0.0, 0.0, 0.0, 0.0))
            .unwrap();
        let inside = Pose::new(sign * (x_max - 1e-9), 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!(
            inverse_kinematics(&machine, &inside)
                .unwrap()
                .is_reachable()
        );
        let on_limit = (1..3)
            .filter(|&i| {
                at.joints.slide[i].abs() < 1e-12 || (at.joints.slide[i] - 0.270).abs() < 1e-12
            })
            .count();
        assert_eq!(on_limit, 2, "{:?}", at.joints.slide);
        let beyond = inverse_kinematics(
            &machine,
            &Pose::new(sign * (x_max + 1e-9), 0.0, 0.0, 0.0, 0.0, 0.0),
        )
        .unwrap();
        assert!(!beyond.is_reachable());
        assert!(beyond.violations.iter().all(|v| v.limit.is_slide()));
        assert_eq!(beyond.violations.len(), 2);
    }
    for sign in [1.0, -1.0] {
        let at = inverse_kinematics(&machine, &Pose::new(0.0, sign * 0.135, 0.0, 0.0, 0.0, 0.0))
            .unwrap();
        let inside = Pose::new(0.0, sign * (0.135 - 1e-9), 0.0, 0.0, 0.0, 0.0);
        assert!(
            inverse_kinematics(&machine, &inside)
                .unwrap()
                .is_reachable()
        );
        let d1 = at.joints.slide[0];
        assert!((d1 - 0.135 - sign * 0.135).abs() < 1e-12);
        let beyond = inverse_kinematics(
            &machine,
            &Pose::new(0.0, sign * (0.135 + 1e-9), 0.0, 0.0, 0.0, 0.0),
        )
        .unwrap();
        let codes: Vec<_> = beyond.violations.iter().map(|v| v.code()).collect();
        let expected = if sign > 0.0 { "d1_max" } else { "d1_min" };
        assert_eq!(codes, vec![expected.to_string()]);
    }
}

/// A pure heave changes only the leg lengths: l = sqrt(150² + (550 + z)²).
#[test]
fn heave_changes_leg_lengths_in_closed_form() {
    let machine = Platform::paper_optimum();
    let ik = inverse_kinematics(&machine, &Pose::new(0.0, 0.0, 0.1, 0.0, 0.0, 0.0)).unwrap();
    for i in 0..3 {
        assert!((ik.joints.slide[i] - 0.135).abs() < TOL);
        assert!((ik.joints.leg[i] - 0.150f64.hypot(0.650)).abs() < TOL);
    }
}

/// Yawing by γ moves joint 1 to r_p (cos γ, sin γ): along slideway 1 (the y axis) by
/// r_p sin γ, leaving a leg of sqrt((r_s - r_p cos γ)² + Z_h²).
#[test]
fn yaw_moves_carriages_in_closed_form() {
    let machine = Platform::paper_optimum();
    let g = deg(20.0);
    let ik = inverse_kinematics(&machine, &Pose::new(0.0, 0.0, 0.0, 0.0, 0.0, g)).unwrap();
    assert!((ik.joints.slide[0] - (0.135 + 0.2 * g.sin())).abs() < TOL);
    assert!((ik.joints.leg[0] - (0.35 - 0.2 * g.cos()).hypot(0.55)).abs() < TOL);
}

/// Every violated limit is reported with its amount.
#[test]
fn violations_name_each_limit_and_margin() {
    let machine = Platform::paper_optimum();
    // 200 mm up: each leg is sqrt(150² + 750²) = 764.853 mm > 735.088 mm.
    let ik = inverse_kinematics(&machine, &Pose::new(0.0, 0.0, 0.2, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(ik.violations.len(), 3);
    let expected = 0.150f64.hypot(0.750) - (0.150f64.hypot(0.550) + 0.165);
    for (i, v) in ik.violations.iter().enumerate() {
        assert_eq!(v.limit, LimitKind::LegMax);
        assert_eq!(v.leg, i + 1);
        assert!((v.excess() - expected).abs() < TOL);
    }
    let text = ik.violations[0].to_string();
    assert!(text.contains("leg 1") && text.contains("29.765"), "{text}");
}

/// The spherical-joint cone is centred on the home leg axis; tilting the platform bends it.
#[test]
fn optional_limits_are_checked() {
    let limits = Limits {
        spherical_joint_cone: Some(deg(10.0)),
        leg_tilt_range: Some([deg(-25.0), deg(5.0)]),
        leg_clearance: Some(mm(100.0)),
    };
    let machine = Platform::from_geometry("t", SymmetricGeometry::PAPER_OPTIMUM, limits).unwrap();
    let home = inverse_kinematics(&machine, &Pose::HOME).unwrap();
    assert!(home.is_reachable());
    for leg in &home.legs {
        assert!(leg.cone_angle().abs() < 1e-7);
        assert!((leg.tilt() - (-(150.0f64).atan2(550.0))).abs() < TOL);
    }
    // Rolling by 15° bends the joints by more than 10°.
    let rolled =
        inverse_kinematics(&machine, &Pose::new(0.0, 0.0, 0.0, deg(15.0), 0.0, 0.0)).unwrap();
    assert!(
        rolled
            .violations
            .iter()
            .any(|v| v.limit == LimitKind::SphericalCone)
    );
    // Moving x by +150 mm tilts leg 1 (whose plane is the x-z plane) outward by ~0°.
    let far = inverse_kinematics(&machine, &Pose::new(0.15, 0.0, 0.0, 0.0, 0.0, 0.0)).unwrap();
    let tilt1 = far.legs[0].tilt();
    assert!((tilt1 - (0.0f64).atan2(0.55)).abs() < TOL, "{tilt1}");
}

#[test]
fn clearance_between_legs_is_the_segment_distance() {
    use trislide::kinematics::segment_distance;
    use trislide::math::Vector3;
    let d = segment_distance(
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.5, 1.0, 2.0),
        Vector3::new(0.5, -1.0, 2.0),
    );
    assert!((d - 2.0).abs() < TOL);
    // Parallel, offset past the end.
    let d = segment_distance(
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(2.0, 1.0, 0.0),
        Vector3::new(3.0, 1.0, 0.0),
    );
    assert!((d - 2f64.sqrt()).abs() < TOL);
    let machine = Platform::from_geometry(
        "t",
        SymmetricGeometry::PAPER_OPTIMUM,
        Limits {
            leg_clearance: Some(mm(2000.0)),
            ..Limits::default()
        },
    );
    // No two legs are 2 m apart at home.
    assert!(
        matches!(machine, Err(trislide::Error::InvalidPlatform { ref field, .. })
        if field == "limits.leg_clearance_mm")
    );
}

/// The explicit form built from the symmetric parameters is the same machine.
#[test]
fn explicit_form_matches_the_symmetric_one() {
    let symmetric = Platform::paper_optimum();
    let s = symmetric.slideways();
    let explicit = ExplicitGeometry {
        slideway_starts: [s[0].start, s[1].start, s[2].start],
        slideway_ends: [s[0].end(), s[1].end(), s[2].end()],
        platform_joints: *symmetric.platform_joints(),
        home_height: 0.55,
        leg_min_length: symmetric.leg_length_range()[0],
        leg_stroke: 0.33,
    };
    let machine = Platform::from_explicit("e", explicit, Limits::default()).unwrap();
    let pose = Pose::new(0.03, -0.02, 0.05, 0.1, -0.05, 0.2);
    let a = inverse_kinematics(&symmetric, &pose).unwrap();
    let b = inverse_kinematics(&machine, &pose).unwrap();
    for i in 0..3 {
        assert!((a.joints.slide[i] - b.joints.slide[i]).abs() < TOL);
        assert!((a.joints.leg[i] - b.joints.leg[i]).abs() < TOL);
    }
}

/// The leg frame of eqs. 7-10: i along the leg, j = i × (-k) normalised (= -u_i while the leg
/// leans inward), k = i × j; orthonormal and right-handed.
#[test]
fn leg_frames_are_the_papers() {
    let machine = Platform::paper_optimum();
    let ik = inverse_kinematics(&machine, &Pose::new(0.02, -0.01, 0.03, 0.1, 0.05, -0.1)).unwrap();
    for leg in &ik.legs {
        let f = leg.frame();
        assert!((f.transpose() * f - trislide::math::Matrix3::identity()).amax() < 1e-12);
        assert!((f.determinant() - 1.0).abs() < 1e-12);
        let i = f.column(0).into_owned();
        let paper_j = i.cross(&(-trislide::math::Vector3::z())).normalize();
        assert!((f.column(1) - paper_j).amax() < 1e-12);
        assert!((f.column(2) - i.cross(&paper_j)).amax() < 1e-12);
        // The leg stays orthogonal to its slideway.
        assert!(leg.axis.dot(&leg.slideway).abs() < 1e-12);
    }
}
