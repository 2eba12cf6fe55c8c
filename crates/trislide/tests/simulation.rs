//! Forward dynamics: it inverts the inverse dynamics, and integrating the inverse-dynamics
//! efforts of a motion reproduces that motion.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3};
use trislide::dynamics::{
    DynamicModel, Friction, MassProperties, MotionState, STANDARD_GRAVITY, inverse_dynamics,
};
use trislide::motion::{Motion, Sinusoid};
use trislide::simulation::{ComputedTorque, OpenLoop, Pd, State, forward_dynamics, simulate};
use trislide::{Platform, Pose};

fn model() -> DynamicModel {
    DynamicModel {
        mass: MassProperties {
            platform_mass: 180.0,
            platform_com: Vector3::new(0.01, 0.0, 0.12),
            platform_inertia: Matrix3::new(14.0, 0.2, 0.0, 0.2, 15.0, -0.1, 0.0, -0.1, 20.0),
            carriage_mass: 15.0,
            housing_mass: 9.0,
            housing_com: 0.18,
            housing_inertia: [0.02, 0.15],
            rod_mass: 3.0,
            rod_com: 0.25,
            rod_inertia: [0.003, 0.06],
            gravity: STANDARD_GRAVITY,
        },
        friction: Friction::default(),
    }
}

fn motion() -> Motion {
    let sines = [
        (0, 0.04, 0.5),
        (1, 0.03, 0.7),
        (2, 0.03, 0.9),
        (3, 0.08, 0.6),
        (4, 0.06, 0.8),
        (5, 0.1, 0.4),
    ]
    .map(|(axis, amplitude, frequency)| Sinusoid {
        axis,
        amplitude,
        frequency,
        phase: 0.2 * axis as f64,
        offset: 0.0,
    });
    Motion {
        sines: sines.to_vec(),
        ..Motion::default()
    }
}

fn state_of(platform: &Platform, m: &MotionState) -> State {
    State {
        placement: trislide::Placement::from_pose(&m.pose, platform.home_height()),
        twist: m.twist,
    }
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    let machine = Platform::paper_optimum();
    let model = model();
    for k in 0..20 {
        let s = motion().sample(0.37 * f64::from(k)).state();
        let tau = inverse_dynamics(&machine, &model, &s).unwrap().efforts();
        let accel = forward_dynamics(&machine, &model, &state_of(&machine, &s), &tau).unwrap();
        let want = [s.acceleration.linear, s.acceleration.angular];
        for i in 0..3 {
            assert!((accel[i] - want[0][i]).abs() < 1e-9 * (1.0 + want[0][i].abs()));
            assert!((accel[3 + i] - want[1][i]).abs() < 1e-9 * (1.0 + want[1][i].abs()));
        }
    }
}

/// Open loop: the inverse-dynamics efforts of a motion, integrated from its start for 3 s at
/// 1 ms, reproduce it to 1e-6 m and 1e-6 rad.
#[test]
fn inverse_dynamics_efforts_reproduce_the_motion() {
    let machine = Platform::paper_optimum();
    let model = model();
    let m = motion();
    let mut controller = OpenLoop(|t: f64| {
        inverse_dynamics(&machine, &model, &m.sample(t).state())
            .unwrap()
            .efforts()
    });
    let start = state_of(&machine, &m.sample(0.0).state());
    let samples = simulate(&machine, &model, &mut controller, start, 3.0, 1e-3).unwrap();
    assert_eq!(samples.len(), 3001);
    let mut worst = 0.0f64;
    for s in &samples {
        let want = m.sample(s.t).pose.to_array();
        let got = s.pose.to_array();
        for k in 0..6 {
            worst = worst.max((got[k] - want[k]).abs());
        }
    }
    eprintln!("worst open-loop error {worst:e}");
    assert!(worst < 1e-6, "{worst}");
}

/// Computed torque from a 10 mm, 2° offset: the error dies away, and after 1.5 s the motion
/// is tracked to a micrometre. PD with gravity compensation holds home.
#[test]
fn controllers_track_and_hold() {
    let machine = Platform::paper_optimum();
    let model = model();
    let m = motion();
    let omega = std::f64::consts::TAU * 5.0;
    let mut ct = ComputedTorque {
        platform: &machine,
        model: &model,
        kp: omega * omega,
        kd: 2.0 * omega,
        reference: Box::new(|t| m.sample(t).state()),
        turntable: None,
    };
    let off = Pose::new(0.01, 0.0, -0.01, 0.0, 0.035, 0.0);
    let start = State::at_rest(&machine, &off);
    let samples = simulate(&machine, &model, &mut ct, start, 2.0, 1e-3).unwrap();
    let error = |s: &trislide::simulation::SimulatedSample| {
        let want = m.sample(s.t).pose.to_array();
        (0..6)
            .map(|k| (s.pose.to_array()[k] - want[k]).abs())
            .fold(0.0, f64::max)
    };
    assert!(error(&samples[0]) > 0.009);
    assert!(
        samples
            .iter()
            .filter(|s| s.t > 1.5)
            .all(|s| error(s) < 1e-6),
        "{}",
        error(samples.last().unwrap())
    );

    let mut pd = Pd {
        platform: &machine,
        model: &model,
        kp: 2e5,
        kd: 5e3,
        reference: Box::new(|_| MotionState::at_rest(Pose::HOME)),
    };
    let samples = simulate(
        &machine,
        &model,
        &mut pd,
        State::at_rest(&machine, &Pose::HOME),
        1.0,
        1e-3,
    )
    .unwrap();
    let last = samples.last().unwrap();
    assert!(
        last.pose.to_array().iter().all(|v| v.abs() < 1e-9),
        "{:?}",
        last.pose
    );
}

#[test]
fn bad_simulations_are_errors() {
    let machine = Platform::paper_optimum();
    let model = model();
    let mut c = OpenLoop(|_| [0.0; 6]);
    let start = State::at_rest(&machine, &Pose::HOME);
    assert!(simulate(&machine, &model, &mut c, start, 1.0, 0.0).is_err());
    assert!(simulate(&machine, &model, &mut c, start, f64::NAN, 1e-3).is_err());
}
