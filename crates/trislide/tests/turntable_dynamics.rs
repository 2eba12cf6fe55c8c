//! The turning base in the dynamics: Newton-Euler and virtual power agree on a spinning,
//! accelerating turntable; the power balance holds with the turntable's `τ Ω`; closed forms
//! for a steady spin (the centripetal load of a point-mass platform, by statics through the
//! Jacobian) and for a turntable accelerating under a still mechanism (the summed inertia).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3, Vector6};
use rand::{Rng, SeedableRng, rngs::StdRng};
use trislide::dynamics::{
    MassProperties, MotionState, STANDARD_GRAVITY, TurntableMotion, energy_on_turntable,
    inverse_dynamics, inverse_dynamics_on_turntable, inverse_dynamics_virtual_work_on_turntable,
    vertical_angular_momentum,
};
use trislide::motion::{Motion, Sinusoid};
use trislide::{Platform, Pose, Twist};

mod common;
use common::{mass, model};

fn random_state(rng: &mut StdRng) -> MotionState {
    let mut v = |s: f64| rng.random_range(-s..s);
    let pose = Pose::new(v(0.08), v(0.08), v(0.06), v(0.15), v(0.15), v(0.3));
    MotionState {
        pose,
        twist: Twist {
            linear: Vector3::new(v(0.5), v(0.5), v(0.5)),
            angular: Vector3::new(v(1.0), v(1.0), v(1.0)),
        },
        acceleration: Twist {
            linear: Vector3::new(v(5.0), v(5.0), v(5.0)),
            angular: Vector3::new(v(10.0), v(10.0), v(10.0)),
        },
    }
}

#[test]
fn newton_euler_and_virtual_power_agree_on_a_turning_base() {
    let machine = Platform::paper_optimum();
    let m = model(mass());
    let mut rng = StdRng::seed_from_u64(14);
    for _ in 0..200 {
        let state = random_state(&mut rng);
        let spin = TurntableMotion {
            rate: rng.random_range(-2.5..2.5),
            acceleration: rng.random_range(-3.0..3.0),
        };
        let ne = inverse_dynamics_on_turntable(&machine, &m, &state, &spin).unwrap();
        let (vw, torque) =
            inverse_dynamics_virtual_work_on_turntable(&machine, &m, &state, &spin).unwrap();
        let scale = ne.efforts().iter().fold(1.0f64, |a, f| a.max(f.abs()));
        for (a, b) in ne.efforts().iter().zip(vw) {
            assert!((a - b).abs() < 1e-9 * scale, "{a} vs {b}");
        }
        assert!(
            (ne.turntable - torque).abs() < 1e-9 * scale.max(ne.turntable.abs()),
            "{} vs {torque}",
            ne.turntable
        );
        // The spin changes the efforts.
        let still = inverse_dynamics(&machine, &m, &state).unwrap();
        if spin.rate.abs() > 0.5 {
            assert!(
                ne.efforts()
                    .iter()
                    .zip(still.efforts())
                    .any(|(a, b)| (a - b).abs() > 1e-3)
            );
        }
    }
}

/// Six sinusoids on the platform and a turntable speeding up and down.
fn motion() -> (Motion, impl Fn(f64) -> TurntableMotion) {
    let amplitudes = [0.05, 0.04, 0.03, 0.1, 0.08, 0.15];
    let sines = (0..6)
        .map(|axis| Sinusoid {
            axis,
            amplitude: amplitudes[axis],
            frequency: 0.4 + 0.23 * axis as f64,
            phase: 0.7 * axis as f64,
            offset: 0.0,
        })
        .collect();
    let spin = |t: f64| TurntableMotion {
        rate: 1.5 + 0.8 * (0.9 * t).sin(),
        acceleration: 0.8 * 0.9 * (0.9 * t).cos(),
    };
    (
        Motion {
            sines,
            ..Motion::default()
        },
        spin,
    )
}

#[test]
fn the_power_balance_includes_the_turntable() {
    let machine = Platform::paper_optimum();
    let m = model(mass());
    let (motion, spin) = motion();
    let total = |t: f64| {
        let (k, u) =
            energy_on_turntable(&machine, &m.mass, &motion.sample(t).state(), spin(t).rate)
                .unwrap();
        k + u
    };
    for step in 0..30 {
        let t = 0.1 + step as f64 * 0.211;
        let h = 1e-4;
        let de = (-total(t + 2.0 * h) + 8.0 * total(t + h) - 8.0 * total(t - h)
            + total(t - 2.0 * h))
            / (12.0 * h);
        let id = inverse_dynamics_on_turntable(&machine, &m, &motion.sample(t).state(), &spin(t))
            .unwrap();
        let power = id.power() + id.turntable * spin(t).rate;
        let scale = id
            .efforts()
            .iter()
            .zip(id.rates.to_array())
            .map(|(f, r)| (f * r).abs())
            .sum::<f64>()
            .max((id.turntable * spin(t).rate).abs())
            .max(1.0);
        assert!(
            (power - de).abs() <= 1e-6 * scale,
            "t {t}: power {power} vs dE/dt {de}"
        );
    }
}

#[test]
fn an_accelerating_turntable_under_a_still_mechanism_needs_its_summed_inertia() {
    let machine = Platform::paper_optimum();
    let m = model(mass());
    for pose in [
        Pose::HOME,
        Pose::from_mm_deg([40.0, -30.0, 20.0, 5.0, -4.0, 12.0]),
    ] {
        let still = MotionState::at_rest(pose);
        // The mechanism's inertia about the axis: its angular momentum at 1 rad/s (summed by
        // hand at home in the dynamics tests).
        let inertia = vertical_angular_momentum(&machine, &m.mass, &still, 1.0).unwrap();
        let spin = TurntableMotion {
            rate: 0.0,
            acceleration: 0.7,
        };
        let id = inverse_dynamics_on_turntable(&machine, &m, &still, &spin).unwrap();
        assert!(
            (id.turntable - 0.7 * inertia).abs() < 1e-9 * inertia,
            "{} vs {}",
            id.turntable,
            0.7 * inertia
        );
    }
}

/// A point-mass platform (at the origin of {P}, massless legs and carriages) spinning
/// steadily off the axis: the legs carry its weight and its centripetal force, which is
/// statics through the Jacobian, `τ = J⁻ᵀ (m (a − g), 0)` with `a = −Ω² r` horizontal; at
/// home the spin needs no torque and changes nothing (the platform on the axis).
#[test]
fn a_steady_spin_loads_the_legs_with_the_centripetal_force() {
    let machine = Platform::paper_optimum();
    let m = model(MassProperties {
        platform_mass: 120.0,
        platform_com: Vector3::zeros(),
        platform_inertia: Matrix3::zeros(),
        carriage_mass: 0.0,
        housing_mass: 0.0,
        housing_com: 0.1,
        housing_inertia: [0.0, 0.0],
        rod_mass: 0.0,
        rod_com: 0.1,
        rod_inertia: [0.0, 0.0],
        gravity: STANDARD_GRAVITY,
    });
    let omega = 2.0;
    let spin = TurntableMotion {
        rate: omega,
        acceleration: 0.0,
    };
    let at_home =
        inverse_dynamics_on_turntable(&machine, &m, &MotionState::at_rest(Pose::HOME), &spin)
            .unwrap();
    let plain = inverse_dynamics(&machine, &m, &MotionState::at_rest(Pose::HOME)).unwrap();
    assert!(at_home.turntable.abs() < 1e-9);
    for (a, b) in at_home.efforts().iter().zip(plain.efforts()) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    let pose = Pose::from_mm_deg([100.0, 40.0, 10.0, 0.0, 0.0, 0.0]);
    let id =
        inverse_dynamics_on_turntable(&machine, &m, &MotionState::at_rest(pose), &spin).unwrap();
    let r = Vector3::new(0.1, 0.04, 0.0);
    let force = (-r * omega * omega - Vector3::new(0.0, 0.0, -STANDARD_GRAVITY)) * 120.0;
    let j = trislide::jacobian(&machine, &pose).unwrap();
    let wrench = Vector6::new(force.x, force.y, force.z, 0.0, 0.0, 0.0);
    let tau = j.transpose().lu().solve(&wrench).unwrap();
    for k in 0..6 {
        assert!(
            (id.efforts()[k] - tau[k]).abs() < 1e-8 * tau.norm(),
            "{k}: {} vs {}",
            id.efforts()[k],
            tau[k]
        );
    }
    // Steady, so the angular momentum about the axis does not change: no torque.
    assert!(id.turntable.abs() < 1e-9, "{}", id.turntable);
}

/// The forward dynamics on the turntable undoes the inverse dynamics on it: the efforts of a
/// state's acceleration give that acceleration back.
#[test]
fn forward_dynamics_on_a_turning_base_inverts_the_inverse_dynamics() {
    use trislide::simulation::{State, forward_dynamics_on_turntable};
    let machine = Platform::paper_optimum();
    let m = model(mass());
    let mut rng = StdRng::seed_from_u64(15);
    for _ in 0..50 {
        let s = random_state(&mut rng);
        let spin = TurntableMotion {
            rate: rng.random_range(-2.0..2.0),
            acceleration: rng.random_range(-2.0..2.0),
        };
        let efforts = inverse_dynamics_on_turntable(&machine, &m, &s, &spin)
            .unwrap()
            .efforts();
        let state = State {
            placement: trislide::Placement::from_pose(&s.pose, machine.home_height()),
            twist: s.twist,
        };
        let accel = forward_dynamics_on_turntable(&machine, &m, &state, &efforts, &spin).unwrap();
        let want = [s.acceleration.linear, s.acceleration.angular];
        for k in 0..6 {
            let w = want[k / 3][k % 3];
            assert!(
                (accel[k] - w).abs() < 1e-6 * (1.0 + w.abs()),
                "{k}: {} vs {w}",
                accel[k]
            );
        }
    }
}
