//! Model files for the tools around the machine: MJCF for MuJoCo (and Pinocchio's MJCF
//! reader), URDF for ROS with the loops beside it in a YAML, and the MJCF configuration
//! `qpos` of a pose.
//!
//! Both files hold one open tree closed by two loops. The root body `base` carries, per leg
//! i, `carriage{i}` on the slide joint `d{i}` along the slideway `u_i` (its value the carriage
//! coordinate `d_i`, metres, 0 at the slideway's start), `housing{i}` on the hinge `tilt{i}`
//! about `u_i` through `b_i` (the leg tilt θ_i of SPEC.md, radians, 0 upright) and `rod{i}`
//! on the slide joint `l{i}` along the leg (the leg length `l_i`, metres), whose origin is
//! the spherical joint's centre (site `tip{i}`). The platform hangs from `rod1` by the ball
//! `platform_ball` at `tip1`; its body frame has `{P}`'s axes and its origin at spherical
//! joint 1, with sites `joint1..3` at the joints and `platform_frame` at `{P}`'s origin. Legs
//! 2 and 3 close on the platform: MJCF `<connect site1="tip{i}" site2="joint{i}"/>`, the
//! YAML's `closed_loop` frame pairs.
//!
//! The housing's body frame has x along `u_i`, z along the slideway's upright (the leg's
//! direction at zero tilt) and y = z × x, so that a positive hinge angle tilts the leg
//! towards `u_i × upright`, as [`crate::LegState::tilt`] measures it. Inertias come from the
//! description's `[mass]` table (SPEC.md "Dynamics"): the carriage a point mass (it only
//! translates), the housing and the rod their mass at their centre along the leg with the
//! principal inertia `(transverse, transverse, axial)`, the platform its full inertia.
//!
//! The MJCF's bodies are placed at home and each slide and hinge joint's `ref` is its home
//! value, so the model's reference configuration `qpos0` (what `mj_resetData` gives and
//! MuJoCo's viewer opens) is home with the loops closed; the joint values keep their meaning
//! (`d_i` from the slideway's start, the tilt from upright, the leg length), and the ball's
//! quaternion is the identity at home. The `home` keyframe holds the same values.
//!
//! Friction (the description's `[friction]` table, SPEC.md "Dynamics") goes on the actuated
//! joints: the viscous coefficient as the joint's `damping` (N·s/m, exactly the model's
//! `c q̇`) and the Coulomb force as its `frictionloss` (N), MuJoCo's dry friction, which it
//! solves as a constraint bounded by that force, made as stiff as the loops (`solreffriction`
//! at two steps, `solimpfriction` near 1); trislide smooths `sign(q̇)` over
//! [`crate::dynamics::COULOMB_SMOOTHING_SPEED`] instead, so the two differ only while a joint
//! is slower than that. The URDF carries the same two numbers as `<dynamics damping
//! friction>`. [`ExportOptions::friction`] off leaves both out.

use std::fmt::Write as _;

use crate::dynamics::{ActuatorFriction, Friction, MassProperties};
use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::inverse::inverse_kinematics;
use crate::machine::Machine;
use crate::math::{Matrix3, Real, Vector3, euler_from_rotation};
use crate::pose::Pose;

/// Names of the MJCF `qpos` entries, in the model's order (the ball as a quaternion
/// `w, x, y, z`).
pub const QPOS_NAMES: [&str; 13] = [
    "d1",
    "tilt1",
    "l1",
    "platform_ball_w",
    "platform_ball_x",
    "platform_ball_y",
    "platform_ball_z",
    "d2",
    "tilt2",
    "l2",
    "d3",
    "tilt3",
    "l3",
];

/// The actuated joints, in the order of `q`.
pub const ACTUATED: [&str; 6] = ["d1", "d2", "d3", "l1", "l2", "l3"];

/// What an export writes beyond the machine itself.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// Write small nominal masses when the description has no `[mass]` table (and say so in
    /// the file) instead of failing.
    /// With a `[mass]` table it changes nothing: the description's masses are written (see
    /// [`kinematic_only_is_ignored`]).
    pub kinematic_only: bool,
    /// Keyframes beyond `home`: a name and a pose each (MJCF only).
    pub keyframes: Vec<(String, Pose)>,
    /// Integration step, s (MJCF `<option timestep>`; at most 0.5 ms is near-rigid loops).
    pub timestep: Real,
    /// Write the description's friction on the actuated joints (MJCF `damping` and
    /// `frictionloss`, URDF `<dynamics>`); off, the model is frictionless.
    pub friction: bool,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            kinematic_only: false,
            keyframes: Vec::new(),
            timestep: 5e-4,
            friction: true,
        }
    }
}

/// Masses of a kinematic-only export, kg: small enough not to matter, large enough for a
/// simulator.
const NOMINAL_MASS: Real = 0.01;

/// The mass properties to write: the description's, or nominal ones.
fn mass_of(machine: &Machine, options: &ExportOptions) -> Result<(MassProperties, bool)> {
    match (&machine.dynamics, options.kinematic_only) {
        (Some(model), _) => Ok((model.mass, false)),
        (None, true) => Ok((
            MassProperties {
                platform_mass: NOMINAL_MASS,
                platform_com: Vector3::zeros(),
                platform_inertia: Matrix3::identity() * 1e-6,
                carriage_mass: NOMINAL_MASS,
                housing_mass: NOMINAL_MASS,
                housing_com: 0.0,
                housing_inertia: [1e-6, 1e-6],
                rod_mass: NOMINAL_MASS,
                rod_com: 0.0,
                rod_inertia: [1e-6, 1e-6],
                gravity: crate::dynamics::STANDARD_GRAVITY,
            },
            true,
        )),
        (None, false) => Err(Error::InvalidDescription {
            origin: machine.origin.clone(),
            reason: "the description has no [mass] table: the model needs the bodies' masses \
                     and inertias (add [mass], or export with --kinematic-only for nominal ones)"
                .into(),
        }),
    }
}

/// Whether `options.kinematic_only` is asked for on a machine that has a `[mass]` table,
/// where it changes nothing (front ends say so).
#[must_use]
pub fn kinematic_only_is_ignored(machine: &Machine, options: &ExportOptions) -> bool {
    options.kinematic_only && machine.dynamics.is_some()
}

/// The friction written on the actuated joints: the slides' and the legs', or none.
fn friction_of(machine: &Machine, options: &ExportOptions) -> Friction {
    match (&machine.dynamics, options.friction) {
        (Some(model), true) => model.friction,
        _ => Friction::default(),
    }
}

/// The MJCF attributes of one actuated joint's friction (empty for none).
fn mjcf_friction(f: &ActuatorFriction) -> String {
    let mut text = String::new();
    if f.viscous != 0.0 {
        let _ = write!(text, " damping=\"{}\"", num(f.viscous));
    }
    if f.coulomb != 0.0 {
        let _ = write!(text, " frictionloss=\"{}\"", num(f.coulomb));
    }
    text
}

/// A number as the shortest decimal that reads back to it.
fn num(v: Real) -> String {
    // Rust's `Debug` for f64 is the shortest round-trip form ("0.1", "1e-7"); `-0` is "0".
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:?}")
    }
}

fn vec3(v: &Vector3) -> String {
    format!("{} {} {}", num(v.x), num(v.y), num(v.z))
}

/// A rotation as an MJCF quaternion `w x y z`.
fn quat(r: &Matrix3) -> String {
    let q = nalgebra::UnitQuaternion::from_matrix(r);
    let q = q.quaternion();
    format!("{} {} {} {}", num(q.w), num(q.i), num(q.j), num(q.k))
}

/// The housing's body frame of leg i in `{B}`: columns x = `u_i`, y = upright × `u_i`,
/// z = upright.
fn housing_frame(platform: &Platform, i: usize) -> Matrix3 {
    let s = &platform.slideways()[i];
    let (x, z) = (s.direction, s.upright);
    Matrix3::from_columns(&[x, z.cross(&x), z])
}

/// The tilt angles of the legs at home, radians (the hinges' `ref`).
fn home_tilts(platform: &Platform) -> Result<[Real; 3]> {
    Ok(inverse_kinematics(platform, &Pose::HOME)?
        .legs
        .map(|l| l.tilt()))
}

/// The platform's rotation relative to rod 1 at `pose`, undone by rod 1's rotation `turn`
/// (radians) about `u_1`: `R_u1(turn) · R`.
fn ball_rotation(platform: &Platform, pose: &Pose, turn: Real) -> nalgebra::UnitQuaternion<Real> {
    let u1 = nalgebra::Unit::new_normalize(platform.slideways()[0].direction);
    let undo = nalgebra::Rotation3::from_axis_angle(&u1, turn);
    let q = nalgebra::UnitQuaternion::from_matrix(&(undo.matrix() * pose.rotation()));
    // The hemisphere with w ≥ 0, so that home is (1, 0, 0, 0) and nearby poses near it.
    if q.w < 0.0 {
        nalgebra::UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        q
    }
}

/// The full MJCF configuration of a pose (home-relative), in [`QPOS_NAMES`] order: metres,
/// radians and the ball's unit quaternion `w, x, y, z` (`w ≥ 0`).
///
/// The ball's rotation is `Q = R_u1(θ1_home − θ1) · R` (`R` the pose's rotation, `θ1` leg 1's
/// tilt, `θ1_home` its tilt at home): the identity at home, where the model's bodies are
/// placed.
///
/// # Errors
/// [`Error::InvalidInput`] for a pose that is not finite; an unreachable pose is written all
/// the same (its joints outside their ranges).
pub fn qpos(platform: &Platform, pose: &Pose) -> Result<[Real; 13]> {
    let ik = inverse_kinematics(platform, pose)?;
    let tilt = ik.legs.map(|l| l.tilt());
    let home = home_tilts(platform)?;
    // Platform orientation = R_u1(θ1 − θ1_home) · Q: rod 1 turns about u_1 by its tilt, and
    // the platform body's fixed rotation in rod 1 makes Q the identity at home.
    let q = ball_rotation(platform, pose, home[0] - tilt[0]);
    let q = q.quaternion();
    // The model's joints are geometric: no reading offsets.
    let [d1, d2, d3] = ik.legs.map(|l| l.slide);
    let [l1, l2, l3] = ik.legs.map(|l| l.length);
    Ok([
        d1, tilt[0], l1, q.w, q.i, q.j, q.k, d2, tilt[1], l2, d3, tilt[2], l3,
    ])
}

/// Names of the URDF's joints with a value, in the order of [`urdf_joint_values`].
pub const URDF_JOINT_NAMES: [&str; 12] = [
    "d1",
    "tilt1",
    "l1",
    "platform_ball_x",
    "platform_ball_y",
    "platform_ball_z",
    "d2",
    "tilt2",
    "l2",
    "d3",
    "tilt3",
    "l3",
];

/// The URDF's joint values of a pose, in [`URDF_JOINT_NAMES`] order: as [`qpos`], with the
/// ball's rotation relative to rod 1, `R_u1(−θ1) · R = Rx(a) Ry(b) Rz(c)`, given by its three
/// revolute joints `(a, b, c)` (radians; `b` in [-π/2, π/2]).
///
/// # Errors
/// As [`qpos`].
pub fn urdf_joint_values(platform: &Platform, pose: &Pose) -> Result<[Real; 12]> {
    let q = qpos(platform, pose)?;
    // The URDF's tree is at zero joint values (URDF has no reference positions): the ball
    // turns rod 1's frame into the platform's, `R_u1(−θ1) · R`.
    let ball = ball_rotation(platform, pose, -q[1]);
    let r = ball.to_rotation_matrix().into_inner();
    let b = r[(0, 2)].clamp(-1.0, 1.0).asin();
    let a = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let c = (-r[(0, 1)]).atan2(r[(0, 0)]);
    Ok([
        q[0], q[1], q[2], a, b, c, q[7], q[8], q[9], q[10], q[11], q[12],
    ])
}

fn qpos_text(values: &[Real; 13]) -> String {
    values.iter().map(|v| num(*v)).collect::<Vec<_>>().join(" ")
}

/// Visual sizes (m) from the machine's own scale.
struct Sizes {
    radius: Real,
    housing_length: Real,
    rod_length: Real,
}

fn sizes(platform: &Platform) -> Sizes {
    let [l_min, l_max] = platform.leg_length_range();
    let radius = (platform.platform_radius() * 0.06).clamp(0.005, 0.05);
    Sizes {
        radius,
        housing_length: l_min * 0.9,
        rod_length: (l_max - l_min).max(l_min * 0.2),
    }
}

/// The machine as an MJCF model (MuJoCo 3.x and later; Pinocchio's MJCF reader).
///
/// # Errors
/// [`Error::InvalidDescription`] when the description has no `[mass]` table and
/// `options.kinematic_only` is off; [`Error::InvalidInput`] for a keyframe pose that is not
/// finite or not reachable (named, with the limits it violates), a keyframe named `home` or
/// nothing, or a timestep that is not a positive number of seconds up to 0.01.
pub fn mjcf(machine: &Machine, options: &ExportOptions) -> Result<String> {
    if !(options.timestep.is_finite() && options.timestep > 0.0 && options.timestep <= 0.01) {
        return Err(Error::InvalidInput {
            what: "timestep".into(),
            reason: format!(
                "must be a positive number of seconds up to 0.01, got {}",
                options.timestep
            ),
        });
    }
    let platform = &machine.platform;
    let (mass, nominal) = mass_of(machine, options)?;
    let friction = friction_of(machine, options);
    let keyframes = keyframe_values(platform, &options.keyframes)?;
    let home = inverse_kinematics(platform, &Pose::HOME)?;
    let size = sizes(platform);
    let [l_min, l_max] = platform.leg_length_range();
    let mut x = String::new();
    let name = xml_escape(machine.name());
    let _ = writeln!(x, "<mujoco model=\"{name}\">");
    let _ = writeln!(
        x,
        "  <!-- Written by trislide from {}. Joint values: d, l in m (0 at the slideway's start), \
         tilt in rad (0 upright). -->",
        xml_escape(&machine.origin)
    );
    if nominal {
        let _ = writeln!(
            x,
            "  <!-- Kinematic only: the description has no [mass] table; every body has a \
             nominal mass of {NOMINAL_MASS} kg. Its dynamics are not the machine's. -->"
        );
    }
    let _ = writeln!(
        x,
        "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>"
    );
    let _ = writeln!(
        x,
        "  <option timestep=\"{}\" integrator=\"implicitfast\" gravity=\"0 0 {}\">",
        num(options.timestep),
        num(-mass.gravity)
    );
    let _ = writeln!(x, "    <flag contact=\"disable\"/>");
    let _ = writeln!(x, "  </option>");
    // Offscreen renders up to full HD (MuJoCo's default buffer is 640 × 480).
    let _ = writeln!(x, "  <visual>");
    let _ = writeln!(x, "    <global offwidth=\"1920\" offheight=\"1080\"/>");
    let _ = writeln!(x, "  </visual>");
    let _ = writeln!(x, "  <default>");
    let _ = writeln!(
        x,
        "    <equality solref=\"{} 1\" solimp=\"0.9999 0.9999 0.0001 0.5 2\"/>",
        num(2.0 * options.timestep)
    );
    // The dry friction as stiff as the loops: MuJoCo's default softness lets a joint creep
    // under a force below its frictionloss and lags at every reversal.
    let _ = writeln!(
        x,
        "    <joint solreffriction=\"{} 1\" solimpfriction=\"0.9999 0.9999 0.0001 0.5 2\"/>",
        num(2.0 * options.timestep)
    );
    let _ = writeln!(
        x,
        "    <geom contype=\"0\" conaffinity=\"0\" group=\"1\" rgba=\"0.6 0.65 0.7 1\"/>"
    );
    let _ = writeln!(x, "  </default>");
    let _ = writeln!(x, "  <worldbody>");
    let _ = writeln!(
        x,
        "    <light name=\"top\" pos=\"0 0 3\" dir=\"0 0 -1\" directional=\"true\"/>"
    );
    let _ = writeln!(x, "    <body name=\"base\">");
    // Fixed to the world, so its inertia never matters; Pinocchio's reader wants one.
    let _ = writeln!(
        x,
        "      <inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"1 1 1\"/>"
    );
    let _ = writeln!(
        x,
        "      <geom name=\"base_plate\" type=\"cylinder\" size=\"{} 0.005\" pos=\"0 0 -0.01\" rgba=\"0.3 0.3 0.35 1\"/>",
        num(platform.slideway_radius() * 1.3)
    );
    for (i, s) in platform.slideways().iter().enumerate() {
        let k = i + 1;
        let _ = writeln!(
            x,
            "      <geom name=\"slideway{k}\" type=\"capsule\" size=\"{}\" fromto=\"{} {}\" rgba=\"0.35 0.35 0.4 1\"/>",
            num(size.radius * 0.6),
            vec3(&s.start),
            vec3(&s.end())
        );
    }
    let mut tail = String::new();
    for i in 0..3 {
        let k = i + 1;
        let s = &platform.slideways()[i];
        let h = housing_frame(platform, i);
        let at_home = &home.legs[i];
        let tilt_home = at_home.tilt();
        let d_range = format!("0 {}", num(s.length));
        let mut leg = String::new();
        // Each body sits where home puts it; the joint's `ref` is its value there.
        let _ = writeln!(
            leg,
            "      <body name=\"carriage{k}\" pos=\"{}\">",
            vec3(&(s.start + s.direction * at_home.slide))
        );
        let _ = writeln!(
            leg,
            "        <joint name=\"d{k}\" type=\"slide\" axis=\"{}\" range=\"{d_range}\" limited=\"true\" ref=\"{}\"{}/>",
            vec3(&s.direction),
            num(at_home.slide),
            mjcf_friction(&friction.slide)
        );
        let _ = writeln!(
            leg,
            "        <inertial pos=\"0 0 0\" mass=\"{}\" diaginertia=\"1e-06 1e-06 1e-06\"/>",
            num(mass.carriage_mass)
        );
        let _ = writeln!(
            leg,
            "        <geom name=\"carriage{k}_block\" type=\"box\" size=\"{0} {0} {1}\" quat=\"{2}\" rgba=\"0.8 0.5 0.2 1\"/>",
            num(size.radius * 2.0),
            num(size.radius),
            quat(&h)
        );
        let _ = writeln!(
            leg,
            "        <body name=\"housing{k}\" quat=\"{}\">",
            quat(&(h * rotation_x(tilt_home)))
        );
        let tilt_range = match platform.limits().leg_tilt_range {
            Some([lo, hi]) => format!(" range=\"{} {}\" limited=\"true\"", num(lo), num(hi)),
            None => String::new(),
        };
        let _ = writeln!(
            leg,
            "          <joint name=\"tilt{k}\" type=\"hinge\" axis=\"1 0 0\"{tilt_range} ref=\"{}\"/>",
            num(tilt_home)
        );
        let [axial, transverse] = mass.housing_inertia;
        let _ = writeln!(
            leg,
            "          <inertial pos=\"0 0 {}\" mass=\"{}\" diaginertia=\"{} {} {}\"/>",
            num(mass.housing_com),
            num(mass.housing_mass),
            num(positive(transverse)),
            num(positive(transverse)),
            num(positive(axial))
        );
        let _ = writeln!(
            leg,
            "          <geom name=\"housing{k}_tube\" type=\"capsule\" size=\"{}\" fromto=\"0 0 0 0 0 {}\" rgba=\"0.2 0.4 0.8 1\"/>",
            num(size.radius * 1.2),
            num(size.housing_length)
        );
        let _ = writeln!(
            leg,
            "          <body name=\"rod{k}\" pos=\"0 0 {}\">",
            num(at_home.length)
        );
        let _ = writeln!(
            leg,
            "            <joint name=\"l{k}\" type=\"slide\" axis=\"0 0 1\" range=\"{} {}\" limited=\"true\" ref=\"{}\"{}/>",
            num(l_min),
            num(l_max),
            num(at_home.length),
            mjcf_friction(&friction.leg)
        );
        let [axial, transverse] = mass.rod_inertia;
        let _ = writeln!(
            leg,
            "            <inertial pos=\"0 0 {}\" mass=\"{}\" diaginertia=\"{} {} {}\"/>",
            num(-mass.rod_com),
            num(mass.rod_mass),
            num(positive(transverse)),
            num(positive(transverse)),
            num(positive(axial))
        );
        let _ = writeln!(
            leg,
            "            <geom name=\"rod{k}_shaft\" type=\"capsule\" size=\"{}\" fromto=\"0 0 {} 0 0 0\" rgba=\"0.75 0.75 0.8 1\"/>",
            num(size.radius * 0.7),
            num(-size.rod_length)
        );
        let _ = writeln!(
            leg,
            "            <site name=\"tip{k}\" pos=\"0 0 0\" size=\"{}\"/>",
            num(size.radius)
        );
        if i == 0 {
            platform_body(
                &mut leg,
                platform,
                &mass,
                &(h * rotation_x(tilt_home)),
                &size,
            );
        }
        let _ = writeln!(leg, "          </body>");
        let _ = writeln!(leg, "        </body>");
        let _ = writeln!(leg, "      </body>");
        tail.push_str(&leg);
    }
    x.push_str(&tail);
    let _ = writeln!(x, "    </body>");
    let _ = writeln!(x, "  </worldbody>");
    let _ = writeln!(x, "  <equality>");
    for k in 2..=3 {
        let _ = writeln!(
            x,
            "    <connect name=\"loop{k}\" site1=\"tip{k}\" site2=\"joint{k}\"/>"
        );
    }
    let _ = writeln!(x, "  </equality>");
    let _ = writeln!(x, "  <actuator>");
    for name in ACTUATED {
        let _ = writeln!(
            x,
            "    <motor name=\"{name}\" joint=\"{name}\" gear=\"1\"/>"
        );
    }
    let _ = writeln!(x, "  </actuator>");
    let _ = writeln!(x, "  <keyframe>");
    let _ = writeln!(
        x,
        "    <key name=\"home\" qpos=\"{}\"/>",
        qpos_text(&qpos(platform, &Pose::HOME)?)
    );
    for (key, values) in &keyframes {
        let _ = writeln!(
            x,
            "    <key name=\"{}\" qpos=\"{}\"/>",
            xml_escape(key),
            qpos_text(values)
        );
    }
    let _ = writeln!(x, "  </keyframe>");
    let _ = writeln!(x, "</mujoco>");
    Ok(x)
}

/// The rotation by `angle` (radians) about x.
fn rotation_x(angle: Real) -> Matrix3 {
    *nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), angle).matrix()
}

/// The `qpos` of each keyframe, or the first keyframe that is not finite or not reachable.
fn keyframe_values(
    platform: &Platform,
    keyframes: &[(String, Pose)],
) -> Result<Vec<(String, [Real; 13])>> {
    keyframes
        .iter()
        .map(|(key, pose)| {
            let refuse = |reason: String| Error::InvalidInput {
                what: format!("keyframe {key}"),
                reason,
            };
            if key.trim().is_empty() || key == "home" {
                return Err(refuse(
                    "needs a name other than home (home is always written)".into(),
                ));
            }
            let ik = inverse_kinematics(platform, pose).map_err(|e| refuse(e.to_string()))?;
            if !ik.is_reachable() {
                return Err(refuse(
                    Error::Unreachable {
                        violations: ik.violations,
                    }
                    .to_string(),
                ));
            }
            Ok((key.clone(), qpos(platform, pose)?))
        })
        .collect()
}

/// MuJoCo rejects a zero principal inertia on a moving body: a floor far below any real one.
fn positive(v: Real) -> Real {
    v.max(1e-9)
}

/// The platform body inside rod 1 (MJCF); `h` is rod 1's orientation at home in `{B}`, so
/// the body's rotation `hᵀ` puts it at home with the ball at the identity.
fn platform_body(
    x: &mut String,
    platform: &Platform,
    mass: &MassProperties,
    h: &Matrix3,
    size: &Sizes,
) {
    let joints = platform.platform_joints();
    let p1 = joints[0];
    let _ = writeln!(
        x,
        "            <body name=\"platform\" quat=\"{}\">",
        quat(&h.transpose())
    );
    let _ = writeln!(
        x,
        "              <joint name=\"platform_ball\" type=\"ball\" pos=\"0 0 0\"/>"
    );
    let i = &mass.platform_inertia;
    let _ = writeln!(
        x,
        "              <inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{} {} {} {} {} {}\"/>",
        vec3(&(mass.platform_com - p1)),
        num(mass.platform_mass),
        num(positive(i[(0, 0)])),
        num(positive(i[(1, 1)])),
        num(positive(i[(2, 2)])),
        num(i[(0, 1)]),
        num(i[(0, 2)]),
        num(i[(1, 2)])
    );
    for (k, p) in joints.iter().enumerate() {
        let _ = writeln!(
            x,
            "              <site name=\"joint{}\" pos=\"{}\" size=\"{}\"/>",
            k + 1,
            vec3(&(p - p1)),
            num(size.radius * 0.8)
        );
    }
    let _ = writeln!(
        x,
        "              <site name=\"platform_frame\" pos=\"{}\" size=\"{}\"/>",
        vec3(&-p1),
        num(size.radius * 0.5)
    );
    for (a, b) in [(0, 1), (1, 2), (2, 0)] {
        let _ = writeln!(
            x,
            "              <geom name=\"platform_edge{}{}\" type=\"capsule\" size=\"{}\" fromto=\"{} {}\" rgba=\"0.85 0.85 0.3 1\"/>",
            a + 1,
            b + 1,
            num(size.radius * 0.8),
            vec3(&(joints[a] - p1)),
            vec3(&(joints[b] - p1))
        );
    }
    let _ = writeln!(x, "            </body>");
}

fn xml_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A URDF `<visual>`: a primitive at `xyz` turned by `rot` (an `rpy` text), coloured.
fn urdf_visual(x: &mut String, geometry: &str, xyz: &Vector3, rot: &str, rgba: &str) {
    let _ = writeln!(x, "    <visual>");
    let _ = writeln!(x, "      <origin xyz=\"{}\" rpy=\"{rot}\"/>", vec3(xyz));
    let _ = writeln!(x, "      <geometry>{geometry}</geometry>");
    let _ = writeln!(
        x,
        "      <material name=\"rgba {rgba}\"><color rgba=\"{rgba}\"/></material>"
    );
    let _ = writeln!(x, "    </visual>");
}

/// A URDF cylinder of `radius` from `a` to `b` (the MJCF's capsule between them): its axis
/// z along `b − a`, its origin at the middle.
fn urdf_segment(x: &mut String, radius: Real, a: &Vector3, b: &Vector3, rgba: &str) {
    let along = b - a;
    let rotation =
        nalgebra::Rotation3::rotation_between(&Vector3::z(), &along).unwrap_or_else(|| {
            nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        });
    urdf_visual(
        x,
        &format!(
            "<cylinder radius=\"{}\" length=\"{}\"/>",
            num(radius),
            num(along.norm())
        ),
        &((a + b) / 2.0),
        &rpy(rotation.matrix()),
        rgba,
    );
}

/// The URDF `<dynamics>` of an actuated joint's friction (nothing for none).
fn urdf_dynamics(x: &mut String, f: &ActuatorFriction) {
    if f.viscous != 0.0 || f.coulomb != 0.0 {
        let _ = writeln!(
            x,
            "    <dynamics damping=\"{}\" friction=\"{}\"/>",
            num(f.viscous),
            num(f.coulomb)
        );
    }
}

/// `rpy` of a rotation for URDF (fixed axes x, y, z: `R = Rz(y) Ry(p) Rx(r)`).
fn rpy(r: &Matrix3) -> String {
    let (roll, pitch, yaw) = euler_from_rotation(r);
    format!("{} {} {}", num(roll), num(pitch), num(yaw))
}

/// The machine as a URDF open tree (the ball as three revolute joints `platform_ball_x`,
/// `_y`, `_z` through massless links), with fixed frames `tip{i}` on the rods and
/// `joint{i}` on the platform for the loops of [`loops_yaml`]. The links carry the MJCF's
/// shapes as `<visual>` primitives (its capsules as cylinders), and the actuated joints the
/// friction as `<dynamics damping friction>` (unless [`ExportOptions::friction`] is off).
///
/// # Errors
/// As [`mjcf`] for a missing `[mass]` table.
pub fn urdf(machine: &Machine, options: &ExportOptions) -> Result<String> {
    let platform = &machine.platform;
    let (mass, nominal) = mass_of(machine, options)?;
    let friction = friction_of(machine, options);
    let size = sizes(platform);
    let [l_min, l_max] = platform.leg_length_range();
    let joints = platform.platform_joints();
    let p1 = joints[0];
    let mut x = String::new();
    let _ = writeln!(x, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        x,
        "<!-- Written by trislide from {}. Open tree; the loops tip2-joint2 and tip3-joint3 are \
         in the YAML beside this file. -->",
        xml_escape(&machine.origin)
    );
    if nominal {
        let _ = writeln!(
            x,
            "<!-- Kinematic only: the description has no [mass] table; nominal masses of \
             {NOMINAL_MASS} kg. -->"
        );
    }
    let _ = writeln!(x, "<robot name=\"{}\">", xml_escape(machine.name()));
    let _ = writeln!(x, "  <link name=\"base\">");
    urdf_visual(
        &mut x,
        &format!(
            "<cylinder radius=\"{}\" length=\"0.01\"/>",
            num(platform.slideway_radius() * 1.3)
        ),
        &Vector3::new(0.0, 0.0, -0.01),
        "0 0 0",
        "0.3 0.3 0.35 1",
    );
    for s in platform.slideways() {
        urdf_segment(
            &mut x,
            size.radius * 0.6,
            &s.start,
            &s.end(),
            "0.35 0.35 0.4 1",
        );
    }
    let _ = writeln!(x, "  </link>");
    let inertial = |x: &mut String, m: Real, com: &Vector3, i: &Matrix3| {
        let _ = writeln!(x, "    <inertial>");
        let _ = writeln!(x, "      <origin xyz=\"{}\" rpy=\"0 0 0\"/>", vec3(com));
        let _ = writeln!(x, "      <mass value=\"{}\"/>", num(m));
        let _ = writeln!(
            x,
            "      <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>",
            num(i[(0, 0)]),
            num(i[(0, 1)]),
            num(i[(0, 2)]),
            num(i[(1, 1)]),
            num(i[(1, 2)]),
            num(i[(2, 2)])
        );
        let _ = writeln!(x, "    </inertial>");
    };
    let joint = |x: &mut String,
                 name: &str,
                 kind: &str,
                 parent: &str,
                 child: &str,
                 xyz: &Vector3,
                 rot: &str,
                 axis: Option<&Vector3>,
                 limit: Option<(Real, Real)>,
                 friction: Option<&ActuatorFriction>| {
        let _ = writeln!(x, "  <joint name=\"{name}\" type=\"{kind}\">");
        let _ = writeln!(x, "    <parent link=\"{parent}\"/>");
        let _ = writeln!(x, "    <child link=\"{child}\"/>");
        let _ = writeln!(x, "    <origin xyz=\"{}\" rpy=\"{rot}\"/>", vec3(xyz));
        if let Some(a) = axis {
            let _ = writeln!(x, "    <axis xyz=\"{}\"/>", vec3(a));
        }
        if let Some((lo, hi)) = limit {
            let _ = writeln!(
                x,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"1e6\" velocity=\"100\"/>",
                num(lo),
                num(hi)
            );
        } else if kind == "revolute" {
            let _ = writeln!(
                x,
                "    <limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\" effort=\"1e6\" velocity=\"100\"/>"
            );
        }
        if let Some(f) = friction {
            urdf_dynamics(x, f);
        }
        let _ = writeln!(x, "  </joint>");
    };
    let zero = Vector3::zeros();
    let x_axis = Vector3::x();
    let y_axis = Vector3::y();
    let z_axis = Vector3::z();
    for (i, s) in platform.slideways().iter().enumerate() {
        let k = i + 1;
        let h = housing_frame(platform, i);
        let tiny = Matrix3::identity() * 1e-6;
        let _ = writeln!(x, "  <link name=\"carriage{k}\">");
        inertial(&mut x, mass.carriage_mass, &zero, &tiny);
        urdf_visual(
            &mut x,
            &format!(
                "<box size=\"{0} {0} {1}\"/>",
                num(size.radius * 4.0),
                num(size.radius * 2.0)
            ),
            &zero,
            &rpy(&h),
            "0.8 0.5 0.2 1",
        );
        let _ = writeln!(x, "  </link>");
        joint(
            &mut x,
            &format!("d{k}"),
            "prismatic",
            "base",
            &format!("carriage{k}"),
            &s.start,
            "0 0 0",
            Some(&s.direction),
            Some((0.0, s.length)),
            Some(&friction.slide),
        );
        let [axial, transverse] = mass.housing_inertia;
        let _ = writeln!(x, "  <link name=\"housing{k}\">");
        inertial(
            &mut x,
            mass.housing_mass,
            &Vector3::new(0.0, 0.0, mass.housing_com),
            &Matrix3::from_diagonal(&Vector3::new(transverse, transverse, axial)),
        );
        urdf_segment(
            &mut x,
            size.radius * 1.2,
            &zero,
            &Vector3::new(0.0, 0.0, size.housing_length),
            "0.2 0.4 0.8 1",
        );
        let _ = writeln!(x, "  </link>");
        let tilt_limit = platform.limits().leg_tilt_range.map(|[lo, hi]| (lo, hi));
        joint(
            &mut x,
            &format!("tilt{k}"),
            "revolute",
            &format!("carriage{k}"),
            &format!("housing{k}"),
            &zero,
            &rpy(&h),
            Some(&x_axis),
            tilt_limit,
            None,
        );
        let [axial, transverse] = mass.rod_inertia;
        let _ = writeln!(x, "  <link name=\"rod{k}\">");
        inertial(
            &mut x,
            mass.rod_mass,
            &Vector3::new(0.0, 0.0, -mass.rod_com),
            &Matrix3::from_diagonal(&Vector3::new(transverse, transverse, axial)),
        );
        urdf_segment(
            &mut x,
            size.radius * 0.7,
            &Vector3::new(0.0, 0.0, -size.rod_length),
            &zero,
            "0.75 0.75 0.8 1",
        );
        let _ = writeln!(x, "  </link>");
        joint(
            &mut x,
            &format!("l{k}"),
            "prismatic",
            &format!("housing{k}"),
            &format!("rod{k}"),
            &zero,
            "0 0 0",
            Some(&z_axis),
            Some((l_min, l_max)),
            Some(&friction.leg),
        );
        let _ = writeln!(x, "  <link name=\"tip{k}\"/>");
        joint(
            &mut x,
            &format!("tip{k}_frame"),
            "fixed",
            &format!("rod{k}"),
            &format!("tip{k}"),
            &zero,
            "0 0 0",
            None,
            None,
            None,
        );
        if i == 0 {
            let _ = writeln!(x, "  <link name=\"platform_ball_link_x\"/>");
            let _ = writeln!(x, "  <link name=\"platform_ball_link_y\"/>");
            joint(
                &mut x,
                "platform_ball_x",
                "revolute",
                "rod1",
                "platform_ball_link_x",
                &zero,
                &rpy(&h.transpose()),
                Some(&x_axis),
                None,
                None,
            );
            joint(
                &mut x,
                "platform_ball_y",
                "revolute",
                "platform_ball_link_x",
                "platform_ball_link_y",
                &zero,
                "0 0 0",
                Some(&y_axis),
                None,
                None,
            );
            let _ = writeln!(x, "  <link name=\"platform\">");
            inertial(
                &mut x,
                mass.platform_mass,
                &(mass.platform_com - p1),
                &mass.platform_inertia,
            );
            for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                urdf_segment(
                    &mut x,
                    size.radius * 0.8,
                    &(joints[a] - p1),
                    &(joints[b] - p1),
                    "0.85 0.85 0.3 1",
                );
            }
            let _ = writeln!(x, "  </link>");
            joint(
                &mut x,
                "platform_ball_z",
                "revolute",
                "platform_ball_link_y",
                "platform",
                &zero,
                "0 0 0",
                Some(&z_axis),
                None,
                None,
            );
            for (j, p) in joints.iter().enumerate() {
                let _ = writeln!(x, "  <link name=\"joint{}\"/>", j + 1);
                joint(
                    &mut x,
                    &format!("joint{}_frame", j + 1),
                    "fixed",
                    "platform",
                    &format!("joint{}", j + 1),
                    &(p - p1),
                    "0 0 0",
                    None,
                    None,
                    None,
                );
            }
            let _ = writeln!(x, "  <link name=\"platform_frame\"/>");
            joint(
                &mut x,
                "platform_frame_fixed",
                "fixed",
                "platform",
                "platform_frame",
                &(-p1),
                "0 0 0",
                None,
                None,
                None,
            );
        }
    }
    let _ = writeln!(x, "</robot>");
    Ok(x)
}

/// The loops of the URDF in the YAML form Gepetto's toolbox-parallel-robots loads
/// (`closed_loop` frame pairs with their `type`, `name_mot` the actuated joints).
#[must_use]
pub fn loops_yaml(machine: &Machine) -> String {
    format!(
        "# Loops of {} (trislide export urdf): the URDF's open tree is closed where each\n\
         # frame pair coincides (3D: the points, a spherical joint).\n\
         closed_loop:\n- [tip2, joint2]\n- [tip3, joint3]\ntype: [3D, 3D]\n\
         name_mot: [d1, d2, d3, l1, l2, l3]\njoint_name: []\njoint_type: []\n",
        machine.name()
    )
}
