//! Inverse dynamics speed on the default machine with the shipped (assumed) mass properties
//! (seeded, reproducible).
//!
//! Issue target: at most 2 µs per sample; 10 s of motion at 1 kHz in at most 20 ms.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use trislide::Platform;
use trislide::dynamics::{
    ActuatorFriction, DynamicModel, Friction, MassProperties, MotionState, STANDARD_GRAVITY,
    inverse_dynamics, inverse_dynamics_virtual_work,
};
use trislide::motion::{Motion, Sinusoid};

/// The values of `platforms/paper-optimum.toml`.
fn model() -> DynamicModel {
    DynamicModel {
        mass: MassProperties {
            platform_mass: 180.0,
            platform_com: Vector3::new(0.0, 0.0, 0.12),
            platform_inertia: Matrix3::from_diagonal(&Vector3::new(14.0, 15.0, 20.0)),
            carriage_mass: 15.0,
            housing_mass: 9.0,
            housing_com: 0.18,
            housing_inertia: [0.02, 0.15],
            rod_mass: 3.0,
            rod_com: 0.25,
            rod_inertia: [0.003, 0.06],
            gravity: STANDARD_GRAVITY,
        },
        friction: Friction {
            slide: ActuatorFriction {
                viscous: 60.0,
                coulomb: 25.0,
            },
            leg: ActuatorFriction {
                viscous: 200.0,
                coulomb: 40.0,
            },
        },
    }
}

/// 1024 random motion states (seed 11) inside the workspace.
fn states() -> Vec<MotionState> {
    let mut rng = StdRng::seed_from_u64(11);
    (0..1024)
        .map(|_| {
            let mut r = |a: f64| rng.random_range(-a..a);
            let pose = trislide::Pose::new(r(0.1), r(0.1), r(0.08), r(0.2), r(0.2), r(0.3));
            let rates = [r(0.5), r(0.5), r(0.5), r(1.0), r(1.0), r(1.0)];
            let accelerations = [r(5.0), r(5.0), r(5.0), r(10.0), r(10.0), r(10.0)];
            MotionState::from_pose_derivatives(pose, &rates, &accelerations)
        })
        .collect()
}

fn bench_inverse_dynamics(c: &mut Criterion) {
    let machine = Platform::paper_optimum();
    let model = model();
    let states = states();
    let mut group = c.benchmark_group("dynamics");
    group.throughput(Throughput::Elements(states.len() as u64));
    group.bench_function("newton_euler_1024_states", |b| {
        b.iter(|| {
            for s in &states {
                black_box(inverse_dynamics(&machine, &model, black_box(s)).ok());
            }
        });
    });
    group.bench_function("virtual_work_1024_states", |b| {
        b.iter(|| {
            for s in &states {
                black_box(inverse_dynamics_virtual_work(&machine, &model, black_box(s)).ok());
            }
        });
    });
    // 10 s at 1 kHz: sample the motion (six sinusoids) and solve each sample, one thread.
    let motion = Motion {
        sines: (0..6)
            .map(|axis| Sinusoid {
                axis,
                amplitude: if axis < 3 { 0.04 } else { 0.08 },
                frequency: 0.3 + 0.2 * axis as f64,
                phase: axis as f64,
                offset: 0.0,
            })
            .collect(),
        ..Motion::default()
    };
    group.throughput(Throughput::Elements(10_001));
    group.bench_function("motion_10s_at_1khz", |b| {
        b.iter(|| {
            for k in 0..=10_000 {
                let sample = motion.sample(f64::from(k) * 1e-3);
                black_box(inverse_dynamics(&machine, &model, &sample.state()).ok());
            }
        });
    });
    group.finish();
}

criterion_group!(benches, bench_inverse_dynamics);
criterion_main!(benches);
