//! The model files: what they say and what they refuse. (MuJoCo and Pinocchio load them in
//! `tests/export/`, where the numbers are checked against the simulators.)

use trislide::export::{ExportOptions, QPOS_NAMES, loops_yaml, mjcf, qpos, urdf};
use trislide::{Machine, Pose};

/// The ball's quaternion turns the platform from its home orientation in rod 1's frame:
/// composed with leg 1's tilt from home about its slideway, `R_u1(θ1 − θ1_home)`, it gives the
/// pose's rotation (the rule the MJCF's layout encodes); at home it is the identity.
#[test]
fn the_ball_quaternion_and_the_tilt_give_the_platform_rotation() {
    let machine = Machine::paper_optimum();
    let platform = &machine.platform;
    let home = qpos(platform, &Pose::HOME).unwrap();
    assert_eq!(home[3..7], [1.0, 0.0, 0.0, 0.0]);
    let tilt_home = trislide::inverse_kinematics(platform, &Pose::HOME)
        .unwrap()
        .legs[0]
        .tilt();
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
        let tilt = nalgebra::Rotation3::from_axis_angle(&u1, q[1] - tilt_home);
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
    assert!(text.contains("<global offwidth=\"1920\" offheight=\"1080\"/>"));
    assert_eq!(QPOS_NAMES.len(), 13);
}

/// Each slide and hinge joint's `ref` is its value at home (what `mj_resetData` starts
/// from), the same number as the `home` keyframe's.
#[test]
fn the_joints_refs_are_the_home_keyframe() {
    let machine = Machine::paper_optimum();
    let text = mjcf(&machine, &ExportOptions::default()).unwrap();
    let home = qpos(&machine.platform, &Pose::HOME).unwrap();
    for (k, name) in QPOS_NAMES.iter().enumerate() {
        if name.starts_with("platform_ball") {
            continue;
        }
        let line = text
            .lines()
            .find(|l| l.contains(&format!("<joint name=\"{name}\"")))
            .unwrap();
        let value: f64 = line
            .split("ref=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(value, home[k], "{name}");
    }
}

/// The friction of `[friction]` is on the six actuated joints (damping = viscous N·s/m,
/// frictionloss = Coulomb N; URDF `<dynamics>`), and `friction: false` leaves it out.
#[test]
fn friction_is_written_on_the_actuated_joints_unless_left_out() {
    let mut machine = Machine::paper_optimum();
    let model = machine.dynamics.as_mut().unwrap();
    model.friction.slide.viscous = 12.5;
    model.friction.slide.coulomb = 3.25;
    model.friction.leg.viscous = 40.0;
    model.friction.leg.coulomb = 7.5;
    let text = mjcf(&machine, &ExportOptions::default()).unwrap();
    for (names, c, f) in [
        (["d1", "d2", "d3"], "12.5", "3.25"),
        (["l1", "l2", "l3"], "40.0", "7.5"),
    ] {
        for name in names {
            let line = text
                .lines()
                .find(|l| l.contains(&format!("<joint name=\"{name}\"")))
                .unwrap();
            assert!(
                line.contains(&format!("damping=\"{c}\" frictionloss=\"{f}\"")),
                "{line}"
            );
        }
    }
    assert_eq!(text.matches("frictionloss=").count(), 6);
    let urdf_text = urdf(&machine, &ExportOptions::default()).unwrap();
    assert_eq!(
        urdf_text
            .matches("<dynamics damping=\"12.5\" friction=\"3.25\"/>")
            .count(),
        3
    );
    assert_eq!(
        urdf_text
            .matches("<dynamics damping=\"40.0\" friction=\"7.5\"/>")
            .count(),
        3
    );
    let without = ExportOptions {
        friction: false,
        ..ExportOptions::default()
    };
    assert!(!mjcf(&machine, &without).unwrap().contains("frictionloss"));
    assert!(!mjcf(&machine, &without).unwrap().contains("damping"));
    assert!(!urdf(&machine, &without).unwrap().contains("<dynamics"));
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
    // 200 mm up is past the legs' stroke: refused, naming the keyframe and the limit.
    let far = ExportOptions {
        keyframes: vec![(
            "up".into(),
            Pose::from_mm_deg([0.0, 0.0, 200.0, 0.0, 0.0, 0.0]),
        )],
        ..ExportOptions::default()
    };
    assert!(!trislide::is_reachable(
        &machine.platform,
        &far.keyframes[0].1
    ));
    let error = mjcf(&machine, &far).unwrap_err().to_string();
    assert!(
        error.contains("keyframe up") && error.contains("unreachable"),
        "{error}"
    );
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
    // The MJCF's shapes: the base plate and three slideways, a carriage, housing and rod per
    // leg, the platform's three edges.
    assert_eq!(text.matches("<visual>").count(), 4 + 9 + 3);
    let yaml = loops_yaml(&machine);
    assert!(
        yaml.contains("- [tip2, joint2]") && yaml.contains("name_mot: [d1, d2, d3, l1, l2, l3]")
    );
}
