//! Bad input gets a clear error, never a panic.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use trislide::math::deg;
use trislide::{
    Error, ExplicitGeometry, JointVector, Limits, Platform, Pose, SymmetricGeometry,
    forward_kinematics, forward_kinematics_from_home, forward_velocity, inverse_kinematics,
    joint_vector,
};

fn field_of(result: Result<Platform, Error>) -> String {
    match result {
        Err(Error::InvalidPlatform { field, reason }) => {
            assert!(!reason.is_empty());
            field
        }
        other => panic!("expected InvalidPlatform, got {other:?}"),
    }
}

#[test]
fn each_geometry_key_is_validated() {
    for key in [
        "platform_height_mm",
        "base_height_mm",
        "home_height_mm",
        "leg_stroke_mm",
        "slide_range_mm",
        "leg_min_length_mm",
    ] {
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut g = SymmetricGeometry::PAPER_OPTIMUM;
            assert!(g.set(key, bad));
            let field = field_of(Platform::from_geometry("t", g, Limits::default()));
            assert_eq!(field, format!("geometry.{key}"), "value {bad}");
        }
    }
}

#[test]
fn home_out_of_reach_is_an_error() {
    let mut g = SymmetricGeometry::PAPER_OPTIMUM;
    g.leg_min_length = Some(1.0); // home legs are 0.570 m: too short
    let err = Platform::from_geometry("t", g, Limits::default()).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("geometry.leg_min_length_mm"), "{text}");
    assert!(text.contains("home pose"), "{text}");
    let mut g = SymmetricGeometry::PAPER_OPTIMUM;
    g.leg_stroke = 2.0; // l_min would be negative
    assert_eq!(
        field_of(Platform::from_geometry("t", g, Limits::default())),
        "geometry.leg_stroke_mm"
    );
    let mut g = SymmetricGeometry::PAPER_OPTIMUM;
    g.slide_range = 5.0; // longer than the base triangle's side
    assert_eq!(
        field_of(Platform::from_geometry("t", g, Limits::default())),
        "geometry.slide_range_mm"
    );
}

#[test]
fn bad_limits_are_errors() {
    let bad = [
        (
            Limits {
                spherical_joint_cone: Some(-1.0),
                ..Limits::default()
            },
            "limits.spherical_joint_cone_deg",
        ),
        (
            Limits {
                leg_tilt_range: Some([deg(10.0), deg(-10.0)]),
                ..Limits::default()
            },
            "limits.leg_tilt_range_deg",
        ),
        (
            Limits {
                leg_tilt_range: Some([deg(0.0), deg(10.0)]), // home tilt is -15.3°
                ..Limits::default()
            },
            "limits.leg_tilt_range_deg",
        ),
        (
            Limits {
                leg_clearance: Some(f64::NAN),
                ..Limits::default()
            },
            "limits.leg_clearance_mm",
        ),
    ];
    for (limits, key) in bad {
        let field = field_of(Platform::from_geometry(
            "t",
            SymmetricGeometry::PAPER_OPTIMUM,
            limits,
        ));
        assert_eq!(field, key);
    }
}

#[test]
fn degenerate_explicit_geometry_is_an_error() {
    let good = {
        let p = Platform::paper_optimum();
        let s = p.slideways();
        ExplicitGeometry {
            slideway_starts: [s[0].start, s[1].start, s[2].start],
            slideway_ends: [s[0].end(), s[1].end(), s[2].end()],
            platform_joints: *p.platform_joints(),
            home_height: 0.55,
            leg_min_length: 0.4,
            leg_stroke: 0.33,
        }
    };
    let mut g = good;
    g.slideway_ends[1] = g.slideway_starts[1];
    assert_eq!(
        field_of(Platform::from_explicit("e", g, Limits::default())),
        "explicit.slideway_ends_mm"
    );
    let mut g = good;
    g.slideway_ends[0] = g.slideway_starts[0] + trislide::math::Vector3::z();
    assert_eq!(
        field_of(Platform::from_explicit("e", g, Limits::default())),
        "explicit.slideway_ends_mm"
    );
    let mut g = good;
    g.platform_joints[2] = g.platform_joints[1];
    assert_eq!(
        field_of(Platform::from_explicit("e", g, Limits::default())),
        "explicit.platform_joints_mm"
    );
    let mut g = good;
    g.platform_joints[0].x = f64::NAN;
    assert_eq!(
        field_of(Platform::from_explicit("e", g, Limits::default())),
        "explicit.platform_joints_mm"
    );
}

#[test]
fn nan_and_far_poses_are_errors_or_unreachable_never_panics() {
    let machine = Platform::paper_optimum();
    let nan = Pose::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0);
    match inverse_kinematics(&machine, &nan) {
        Err(Error::InvalidInput { what, .. }) => assert_eq!(what, "pose.y"),
        other => panic!("{other:?}"),
    }
    assert!(joint_vector(&machine, &nan).is_err());
    // Far out but finite: computed, and unreachable.
    let far = Pose::new(1e6, -1e6, 1e6, 3.0, 2.0, 1.0);
    let ik = inverse_kinematics(&machine, &far).unwrap();
    assert!(!ik.is_reachable());
    // So far that the values overflow.
    let huge = Pose::new(1e308, 1e308, 1e308, 0.0, 0.0, 0.0);
    assert!(matches!(
        inverse_kinematics(&machine, &huge),
        Err(Error::InvalidInput { .. })
    ));
    // The leg meets its revolute axis: zero length, reported as too short.
    let p = &machine.slideways()[0];
    let ik0 = inverse_kinematics(
        &machine,
        &Pose::new(p.start.x - 0.2, 0.0, -0.55, 0.0, 0.0, 0.0),
    )
    .unwrap();
    assert!(ik0.joints.leg[0].abs() < 1e-12);
    assert!(!ik0.is_reachable());
}

#[test]
fn forward_kinematics_reports_bad_input() {
    let machine = Platform::paper_optimum();
    let q = JointVector::from_array([0.135, 0.135, f64::NAN, 0.57, 0.57, 0.57]);
    match forward_kinematics_from_home(&machine, &q) {
        Err(Error::InvalidInput { what, .. }) => assert_eq!(what, "joints.d3"),
        other => panic!("{other:?}"),
    }
    let q = JointVector::from_array([0.135, 0.135, 0.135, 0.57, 0.57, 0.57]);
    let guess = Pose::new(f64::INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        forward_kinematics(&machine, &q, &guess),
        Err(Error::InvalidInput { .. })
    ));
    // Legs far too short to close the loop: no assembly at all.
    let q = JointVector::from_array([0.135, 0.135, 0.135, 0.01, 0.01, 0.01]);
    match forward_kinematics_from_home(&machine, &q) {
        Err(Error::NotConverged {
            iterations,
            residual,
        }) => {
            assert!(iterations > 0);
            assert!(residual > 1e-6);
        }
        Err(Error::Singular { .. }) => {}
        other => panic!("{other:?}"),
    }
}

/// With the platform flat in the slideways' plane (heave -Z_h) every leg and slideway
/// direction is horizontal and every arm is radial, so no row of J has a z or tilt
/// component: J has rank 3 and Newton cannot start there.
#[test]
fn singular_guess_is_reported() {
    let machine = Platform::paper_optimum();
    let flat = Pose::new(0.0, 0.0, -0.55, 0.0, 0.0, 0.0);
    let j = trislide::jacobian(&machine, &flat).unwrap();
    assert!(trislide::condition_number(&j) > 1e12);
    let q = JointVector::from_array([0.135, 0.135, 0.135, 0.57, 0.57, 0.57]);
    match forward_kinematics(&machine, &q, &flat) {
        Err(Error::Singular { condition }) => assert!(condition > 1e12),
        other => panic!("{other:?}"),
    }
    let rates = JointVector::from_array([0.0, 0.0, 0.0, 0.1, 0.1, 0.1]);
    match forward_velocity(&machine, &flat, &rates) {
        Err(e @ Error::Singular { .. }) => assert!(e.to_string().contains("singular")),
        other => panic!("{other:?}"),
    }
}
