//! Inverse dynamics against what no formula can fake: the two formulations agree, the
//! actuators' power is the rate of change of the energy, statics by closed form and by the
//! gradient of the potential energy, kinematics against finite differences.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use trislide::dynamics::{
    ActuatorFriction, Friction, MotionState, STANDARD_GRAVITY, energy, inverse_dynamics,
    inverse_dynamics_virtual_work, leg_motions,
};
use trislide::motion::{Motion, Sinusoid};

mod common;
use common::{mass, model};
use trislide::{Platform, Pose, Twist, joint_vector};

/// A smooth motion on all six axes (two sinusoids each, 0.3-2.1 Hz).
fn busy_motion(seed: f64) -> Motion {
    let mut sines = Vec::new();
    let amplitudes = [0.06, 0.05, 0.04, 0.12, 0.1, 0.2];
    for axis in 0..6 {
        for k in 0..2 {
            let f = 0.3 + 0.7 * (axis as f64 + 1.0 + seed).sin().abs() + 0.6 * k as f64;
            sines.push(Sinusoid {
                axis,
                amplitude: amplitudes[axis] / (1.0 + k as f64),
                frequency: f,
                phase: seed * (axis as f64 + 1.3) + k as f64,
                offset: 0.0,
            });
        }
    }
    Motion {
        sines,
        ..Motion::default()
    }
}

fn state_strategy() -> impl Strategy<Value = MotionState> {
    let v = || -0.5..0.5f64;
    let a = || -5.0..5.0f64;
    (
        (
            -0.1..0.1f64,
            -0.1..0.1f64,
            -0.1..0.1f64,
            -0.3..0.3f64,
            -0.3..0.3f64,
            -0.4..0.4f64,
        ),
        (v(), v(), v(), v(), v(), v()),
        (a(), a(), a(), a(), a(), a()),
    )
        .prop_map(|(p, r, acc)| {
            MotionState::from_pose_derivatives(
                Pose::new(p.0, p.1, p.2, p.3, p.4, p.5),
                &[r.0, r.1, r.2, r.3, r.4, r.5],
                &[acc.0, acc.1, acc.2, acc.3, acc.4, acc.5],
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Newton-Euler and virtual power, written apart, agree to 1e-9 relative.
    #[test]
    fn newton_euler_and_virtual_work_agree(
        state in state_strategy(),
        friction in any::<bool>(),
        paper_model in any::<bool>(),
    ) {
        let machine = Platform::paper_optimum();
        // The paper's simplified model (massless rod, link centre of mass fixed) is the
        // special case `with_massless_rods`; both formulations cover it.
        let mut m = model(if paper_model { mass().with_massless_rods() } else { mass() });
        if friction {
            m.friction = Friction {
                slide: ActuatorFriction { viscous: 40.0, coulomb: 15.0 },
                leg: ActuatorFriction { viscous: 120.0, coulomb: 30.0 },
            };
        }
        let ne = inverse_dynamics(&machine, &m, &state).unwrap().efforts();
        let vw = inverse_dynamics_virtual_work(&machine, &m, &state).unwrap();
        let scale = ne.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        for k in 0..6 {
            prop_assert!((ne[k] - vw[k]).abs() <= 1e-9 * scale, "{k}: {ne:?} vs {vw:?}");
        }
    }

    /// The revolute joint carries no moment about its own axis.
    #[test]
    fn revolute_joints_carry_no_moment_about_their_axis(state in state_strategy()) {
        let machine = Platform::paper_optimum();
        let id = inverse_dynamics(&machine, &model(mass()), &state).unwrap();
        let legs = leg_motions(&machine, &state).unwrap();
        for i in 0..3 {
            let m = id.revolute_moment[i];
            prop_assert!(m.dot(&legs[i].u).abs() <= 1e-9 * m.norm().max(1.0));
        }
    }
}

/// Power balance: `Σ F q̇ = d(K + U)/dt` along motions, friction off. The energy's derivative
/// is taken numerically (5-point central difference, h = 1e-4 s).
#[test]
fn actuator_power_is_the_rate_of_change_of_energy() {
    let machine = Platform::paper_optimum();
    let m = model(mass());
    for seed in [0.1, 0.7, 1.9, 3.3] {
        let motion = busy_motion(seed);
        let total = |t: f64| {
            let (k, u) = energy(&machine, &m.mass, &motion.sample(t).state()).unwrap();
            k + u
        };
        for step in 0..40 {
            let t = 0.05 + step as f64 * 0.137;
            let h = 1e-4;
            let de = (-total(t + 2.0 * h) + 8.0 * total(t + h) - 8.0 * total(t - h)
                + total(t - 2.0 * h))
                / (12.0 * h);
            let id = inverse_dynamics(&machine, &m, &motion.sample(t).state()).unwrap();
            let power = id.power();
            // The scale: the largest single term Σ |F q̇|.
            let scale: f64 = id
                .efforts()
                .iter()
                .zip(id.rates.to_array())
                .map(|(f, r)| (f * r).abs())
                .sum::<f64>()
                .max(1.0);
            assert!(
                (power - de).abs() <= 1e-6 * scale,
                "seed {seed} t {t}: power {power} vs dE/dt {de} (scale {scale})"
            );
        }
    }
}

/// With friction on, the actuators also supply exactly the friction's power.
#[test]
fn friction_adds_its_own_power() {
    let machine = Platform::paper_optimum();
    let mut m = model(mass());
    let plain = inverse_dynamics(&machine, &m, &busy_motion(0.4).sample(0.8).state()).unwrap();
    m.friction = Friction {
        slide: ActuatorFriction {
            viscous: 50.0,
            coulomb: 20.0,
        },
        leg: ActuatorFriction {
            viscous: 100.0,
            coulomb: 35.0,
        },
    };
    let rubbing = inverse_dynamics(&machine, &m, &busy_motion(0.4).sample(0.8).state()).unwrap();
    let rates = plain.rates.to_array();
    let mut expected = 0.0;
    for (k, r) in rates.iter().enumerate() {
        let (c, f) = if k < 3 { (50.0, 20.0) } else { (100.0, 35.0) };
        expected += (c * r + f * (r / 0.005).clamp(-1.0, 1.0)) * r;
    }
    assert!((rubbing.power() - plain.power() - expected).abs() < 1e-9 * expected.abs().max(1.0));
}

/// At home, at rest, with the paper's simplified model (massless rod; the housing's centre of
/// mass at a fixed distance from the revolute axis) and the platform's centre of mass at its
/// centre: by symmetry every leg carries a third of the platform's weight plus its housing's
/// moment, every linear motor nothing.
#[test]
fn statics_at_home_by_closed_form() {
    let machine = Platform::paper_optimum();
    let mut m = mass().with_massless_rods();
    m.platform_com = Vector3::zeros();
    m.platform_inertia = Matrix3::from_diagonal(&Vector3::new(8.0, 8.0, 14.0));
    let id = inverse_dynamics(&machine, &model(m), &MotionState::at_rest(Pose::HOME)).unwrap();
    let g = STANDARD_GRAVITY;
    let l = 0.15f64.hypot(0.55);
    // The housing's weight gives the spherical joint a force f_t along t = (0.15 z + 0.55 n)/l
    // with f_t = -c_h m_h g 0.15 / l²; the vertical balance then fixes the push along w.
    let f_t = -m.housing_com * m.housing_mass * g * 0.15 / (l * l);
    let along_w = (m.platform_mass * g / 3.0 - f_t * 0.15 / l) / (0.55 / l);
    for i in 0..3 {
        assert!((id.leg[i] - along_w).abs() < 1e-9 * along_w, "{:?}", id.leg);
        assert!(id.slide[i].abs() < 1e-9 * along_w, "{:?}", id.slide);
    }
    // And the three spherical joints hold the platform: Σ F = m_p g up.
    let sum: Vector3<f64> = id.spherical.iter().sum();
    assert!(
        (sum - Vector3::new(0.0, 0.0, m.platform_mass * g)).norm() < 1e-9 * m.platform_mass * g
    );
}

/// Statics anywhere: the efforts at rest are the gradient of the potential energy through the
/// Jacobian, `τ · J δν = dU(δν)`, checked by central differences of `U` along six twists.
#[test]
fn statics_is_the_gradient_of_the_potential_energy() {
    let machine = Platform::paper_optimum();
    let m = model(mass());
    for pose in [
        Pose::HOME,
        Pose::new(0.08, -0.05, 0.06, 0.2, -0.15, 0.35),
        Pose::new(-0.1, 0.09, -0.1, -0.25, 0.2, -0.5),
    ] {
        let id = inverse_dynamics(&machine, &m, &MotionState::at_rest(pose)).unwrap();
        let j = trislide::jacobian(&machine, &pose).unwrap();
        let potential = |p: &Pose| {
            energy(&machine, &m.mass, &MotionState::at_rest(*p))
                .unwrap()
                .1
        };
        for k in 0..6 {
            let mut twist = nalgebra::Vector6::zeros();
            twist[k] = 1.0;
            let h = 1e-5;
            // Move along the twist: T += h v, R = exp(h [ω]×) R.
            let moved = |sign: f64| {
                let origin = pose.origin(machine.home_height())
                    + Vector3::new(twist[0], twist[1], twist[2]) * (sign * h);
                let rotation = trislide::math::rotation_from_vector(
                    &(Vector3::new(twist[3], twist[4], twist[5]) * (sign * h)),
                ) * pose.rotation();
                trislide::Placement { origin, rotation }.to_pose(machine.home_height())
            };
            let du = (potential(&moved(1.0)) - potential(&moved(-1.0))) / (2.0 * h);
            let virtual_power: f64 = (j * twist)
                .iter()
                .zip(id.efforts())
                .map(|(q, f)| q * f)
                .sum();
            assert!(
                (virtual_power - du).abs() < 1e-6 * (1.0 + du.abs()),
                "{pose:?} {k}: {virtual_power} vs {du}"
            );
        }
    }
}

/// Joint rates and accelerations of the leg kinematics against finite differences of the
/// closed-form IK along a motion; the Euler-rate map of the motion state against finite
/// differences of the rotation.
#[test]
fn motion_kinematics_match_finite_differences() {
    let machine = Platform::paper_optimum();
    let motion = busy_motion(2.2);
    let q = |t: f64| {
        joint_vector(&machine, &motion.sample(t).pose)
            .unwrap()
            .to_array()
    };
    for step in 0..20 {
        let t = 0.1 + step as f64 * 0.31;
        let h = 1e-4;
        let id = inverse_dynamics(&machine, &model(mass()), &motion.sample(t).state()).unwrap();
        let (qm, q0, qp) = (q(t - h), q(t), q(t + h));
        for k in 0..6 {
            let rate = (qp[k] - qm[k]) / (2.0 * h);
            let accel = (qp[k] - 2.0 * q0[k] + qm[k]) / (h * h);
            assert!(
                (id.rates.to_array()[k] - rate).abs() < 1e-7,
                "rate {k} at {t}"
            );
            assert!(
                (id.accelerations.to_array()[k] - accel).abs() < 1e-4,
                "accel {k} at {t}"
            );
        }
        // ω and α in {B} from the rotation matrices: [ω]× = Ṙ Rᵀ.
        let state = motion.sample(t).state();
        // Five-point central differences (error h⁴).
        let omega_at = |t: f64| {
            let r = |t: f64| motion.sample(t).pose.rotation();
            let rd = (r(t - 2.0 * h) - r(t + 2.0 * h) + (r(t + h) - r(t - h)) * 8.0) / (12.0 * h);
            let w = rd * r(t).transpose();
            Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)])
        };
        assert!(
            (state.twist.angular - omega_at(t)).norm() < 1e-9,
            "{} vs {}",
            state.twist.angular,
            omega_at(t)
        );
        let k = 1e-3;
        let alpha = (omega_at(t - 2.0 * k) - omega_at(t + 2.0 * k)
            + (omega_at(t + k) - omega_at(t - k)) * 8.0)
            / (12.0 * k);
        assert!(
            (state.acceleration.angular - alpha).norm() < 1e-6,
            "{} vs {}",
            state.acceleration.angular,
            alpha
        );
    }
}

#[test]
fn bad_states_and_masses_are_errors() {
    let machine = Platform::paper_optimum();
    let mut state = MotionState::at_rest(Pose::HOME);
    state.twist = Twist {
        linear: Vector3::new(f64::NAN, 0.0, 0.0),
        angular: Vector3::zeros(),
    };
    assert!(inverse_dynamics(&machine, &model(mass()), &state).is_err());
    assert!(inverse_dynamics_virtual_work(&machine, &model(mass()), &state).is_err());
    let mut m = mass();
    m.platform_mass = -1.0;
    assert!(
        m.validate()
            .unwrap_err()
            .to_string()
            .contains("mass.platform_kg")
    );
    let mut m = mass();
    m.platform_inertia = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 5.0));
    assert!(
        m.validate()
            .unwrap_err()
            .to_string()
            .contains("platform_inertia")
    );
    assert!(mass().validate().is_ok());
    // At the flat-platform singularity the platform equations cannot be solved.
    let flat = MotionState::at_rest(Pose::new(0.0, 0.0, -0.55, 0.0, 0.0, 0.0));
    assert!(inverse_dynamics(&machine, &model(mass()), &flat).is_err());
}

/// At home and at rest on a turntable turning at Ω, the mechanism's vertical angular momentum
/// is `I_z Ω` with `I_z` summed by hand: the platform's `I_zz` plus `m d²` of its centre of
/// mass, each carriage at `r_s`, each housing and rod at its centre's horizontal radius plus
/// its own inertia about the vertical (`I_t (1 - w_z²) + I_a w_z²`).
#[test]
fn vertical_angular_momentum_at_home_by_hand() {
    use trislide::dynamics::vertical_angular_momentum;
    let machine = Platform::paper_optimum();
    let m = mass();
    let omega = 0.7;
    let h =
        vertical_angular_momentum(&machine, &m, &MotionState::at_rest(Pose::HOME), omega).unwrap();
    let l = 0.15f64.hypot(0.55);
    let (wn, wz) = (-0.15 / l, 0.55 / l); // the leg axis: wn along n_i (inward), wz up
    let own = |[a, t]: [f64; 2]| t * (1.0 - wz * wz) + a * wz * wz;
    let c = m.platform_com;
    let mut iz = m.platform_inertia[(2, 2)] + m.platform_mass * (c.x * c.x + c.y * c.y);
    for _ in 0..3 {
        iz += m.carriage_mass * 0.35 * 0.35;
        let rh = 0.35 + wn * m.housing_com;
        iz += m.housing_mass * rh * rh + own(m.housing_inertia);
        let rr = 0.35 + wn * (l - m.rod_com);
        iz += m.rod_mass * rr * rr + own(m.rod_inertia);
    }
    assert!((h - iz * omega).abs() < 1e-12 * iz, "{h} vs {}", iz * omega);
    // And a moving platform on a still turntable: the platform's own spin about z.
    let spinning =
        MotionState::from_pose_derivatives(Pose::HOME, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.3], &[0.0; 6]);
    let h = vertical_angular_momentum(&machine, &m, &spinning, 0.0).unwrap();
    assert!(h > 0.3 * m.platform_inertia[(2, 2)]);
}
