//! The model files: what they say and what they refuse. (MuJoCo and Pinocchio load them in
//! `tests/export/`, where the numbers are checked against the simulators.)

use trislide::export::{ExportOptions, QPOS_NAMES, loops_yaml, mjcf, qpos, urdf};
use trislide::{Machine, Pose};

/// The ball's quaternion turns rod 1's frame into the platform's: composed with leg 1's tilt
/// about its slideway it gives the pose's rotation (the rule the MJCF's layout encodes).
#[test]
fn the_ball_quaternion_and_the_tilt_give_the_platform_rotation() {
    let machine = Machine::paper_optimum();
    let platform = &machine.platform;
    for pose in [
        Pose::HOME,
        Pose::from_mm_deg([20.0, -10.0, 30.0, 5.0, -3.0, 10.0]),
        Pose::from_mm_deg([-40.0, 25.0, -20.0, -8.0, 6.0, -15.0]),
    ] {
        let q = qpos(platform, &pose).unwrap();
        let ball = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q[3], q[4], q[5], q[6],
        ));
        assert!((q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6] - 1.0).abs() < 1e-12);
        assert!(q[3] >= 0.0);
        let u1 = nalgebra::Unit::new_normalize(platform.slideways()[0].direction);
        let tilt = nalgebra::Rotation3::from_axis_angle(&u1, q[1]);
        let r = tilt.matrix() * ball.to_rotation_matrix().matrix();
        assert!((r - pose.rotation()).abs().max() < 1e-12);
        let ik = trislide::inverse_kinematics(platform, &pose).unwrap();
        assert_eq!([q[0], q[7], q[10]], ik.joints.slide);
        assert_eq!([q[2], q[9], q[12]], ik.joints.leg);
        assert_eq!([q[1], q[8], q[11]], ik.legs.map(|l| l.tilt()));
    }
}

#[test]
fn the_mjcf_names_every_joint_site_and_motor() {
    let text = mjcf(&Machine::paper_optimum(), &ExportOptions::default()).unwrap();
    for name in ["d1", "tilt2", "l3", "platform_ball"] {
        assert!(text.contains(&format!("<joint name=\"{name}\"")), "{name}");
    }
    for name in ["tip1", "tip3", "joint2", "platform_frame"] {
        assert!(text.contains(&format!("<site name=\"{name}\"")), "{name}");
    }
    assert_eq!(text.matches("<motor ").count(), 6);
    assert_eq!(text.matches("<connect ").count(), 2);
    assert!(text.contains("timestep=\"0.0005\"") && text.contains("integrator=\"implicitfast\""));
    assert!(text.contains("<key name=\"home\""));
    assert_eq!(QPOS_NAMES.len(), 13);
}

#[test]
fn a_machine_without_mass_is_refused_unless_kinematic_only() {
    let machine = Machine::from_platform(trislide::Platform::paper_optimum());
    let error = mjcf(&machine, &ExportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("[mass]") && error.contains("kinematic-only"),
        "{error}"
    );
    assert!(urdf(&machine, &ExportOptions::default()).is_err());
    let options = ExportOptions {
        kinematic_only: true,
        ..ExportOptions::default()
    };
    assert!(mjcf(&machine, &options).unwrap().contains("Kinematic only"));
    assert!(urdf(&machine, &options).unwrap().contains("Kinematic only"));
}

#[test]
fn keyframes_and_timesteps_are_checked() {
    let machine = Machine::paper_optimum();
    let bad = ExportOptions {
        keyframes: vec![(
            "far".into(),
            Pose::from_mm_deg([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]),
        )],
        ..ExportOptions::default()
    };
    assert!(
        mjcf(&machine, &bad)
            .unwrap_err()
            .to_string()
            .contains("keyframe far")
    );
    let bad = ExportOptions {
        timestep: 0.0,
        ..ExportOptions::default()
    };
    assert!(mjcf(&machine, &bad).is_err());
}

#[test]
fn the_urdf_carries_the_loop_frames_and_the_yaml_names_them() {
    let machine = Machine::paper_optimum();
    let text = urdf(&machine, &ExportOptions::default()).unwrap();
    for link in [
        "tip2",
        "tip3",
        "joint2",
        "joint3",
        "platform_frame",
        "platform",
    ] {
        assert!(text.contains(&format!("<link name=\"{link}\"")), "{link}");
    }
    for joint in ["platform_ball_x", "platform_ball_y", "platform_ball_z"] {
        assert!(text.contains(&format!("<joint name=\"{joint}\" type=\"revolute\"")));
    }
    let yaml = loops_yaml(&machine);
    assert!(
        yaml.contains("- [tip2, joint2]") && yaml.contains("name_mot: [d1, d2, d3, l1, l2, l3]")
    );
}
