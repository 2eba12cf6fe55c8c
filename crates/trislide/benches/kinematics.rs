//! Inverse and forward kinematics speed on the default machine (seeded, reproducible).
//!
//! Issue targets: IK at most 100 ns per pose; FK at most 2 µs warm-started from the previous
//! pose of a smooth trajectory, 5 µs from home; every assembly mode at most 50 µs per joint
//! vector. The tracked trajectory (FK plus the branch checks) has no target of its own.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use trislide::kinematics::rows::{IkRowsOut, inverse_kinematics_rows};
use trislide::{
    JointVector, Platform, Pose, forward_kinematics, forward_kinematics_from_home,
    inverse_kinematics, jacobian, joint_vector,
};

/// 1024 random reachable poses, seed 42.
fn random_poses(machine: &Platform) -> Vec<Pose> {
    let mut rng = StdRng::seed_from_u64(42);
    let mut poses = Vec::new();
    while poses.len() < 1024 {
        let pose = Pose::new(
            rng.random_range(-0.12..0.12),
            rng.random_range(-0.10..0.10),
            rng.random_range(-0.08..0.08),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.5..0.5),
        );
        if inverse_kinematics(machine, &pose).is_ok_and(|ik| ik.is_reachable()) {
            poses.push(pose);
        }
    }
    poses
}

/// A smooth trajectory sampled at 1 kHz: sinusoids on all six axes (0.5-1.3 Hz).
fn smooth_trajectory() -> Vec<Pose> {
    (0..2000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let w = |f: f64| (2.0 * std::f64::consts::PI * f * t).sin();
            Pose::new(
                0.08 * w(0.5),
                0.06 * w(0.7),
                0.05 * w(1.1),
                0.15 * w(0.9),
                0.12 * w(1.3),
                0.2 * w(0.6),
            )
        })
        .collect()
}

fn bench_ik(c: &mut Criterion) {
    let machine = Platform::paper_optimum();
    let poses = random_poses(&machine);
    let mut group = c.benchmark_group("ik");
    group.throughput(Throughput::Elements(poses.len() as u64));
    group.bench_function("joint_vector_1024_poses", |b| {
        b.iter(|| {
            for pose in &poses {
                black_box(joint_vector(&machine, black_box(pose)).ok());
            }
        });
    });
    group.bench_function("full_with_reachability_1024_poses", |b| {
        b.iter(|| {
            for pose in &poses {
                black_box(inverse_kinematics(&machine, black_box(pose)).ok());
            }
        });
    });
    // The same poses as rows of mm and degrees, every output written, four poses a lane group.
    let rows: Vec<f64> = poses.iter().flat_map(Pose::to_mm_deg).collect();
    let (mut joints, mut margin) = (vec![0.0; 6 * 1024], vec![0.0; 6 * 1024]);
    let (mut tilt, mut cone) = (vec![0.0; 3 * 1024], vec![0.0; 3 * 1024]);
    let mut reachable = vec![false; 1024];
    group.bench_function("rows_1024_poses", |b| {
        b.iter(|| {
            let out = IkRowsOut::all(
                &mut joints,
                &mut tilt,
                &mut cone,
                &mut margin,
                &mut reachable,
            );
            black_box(inverse_kinematics_rows(&machine, black_box(&rows), out).unwrap());
        });
    });
    // Only the joints and reachability (every limit still checked).
    group.bench_function("rows_joints_reachable_1024_poses", |b| {
        b.iter(|| {
            let out = IkRowsOut {
                joints_mm: Some(&mut joints),
                reachable: Some(&mut reachable),
                ..IkRowsOut::default()
            };
            black_box(inverse_kinematics_rows(&machine, black_box(&rows), out).unwrap());
        });
    });
    group.bench_function("jacobian_1024_poses", |b| {
        b.iter(|| {
            for pose in &poses {
                black_box(jacobian(&machine, black_box(pose)).ok());
            }
        });
    });
    group.finish();
}

fn bench_fk(c: &mut Criterion) {
    let machine = Platform::paper_optimum();
    let poses = random_poses(&machine);
    let joints: Vec<JointVector> = poses
        .iter()
        .map(|p| joint_vector(&machine, p).expect("reachable"))
        .collect();
    let trajectory = smooth_trajectory();
    let trajectory_joints: Vec<JointVector> = trajectory
        .iter()
        .map(|p| joint_vector(&machine, p).expect("reachable"))
        .collect();
    let mut group = c.benchmark_group("fk");
    group.throughput(Throughput::Elements(joints.len() as u64));
    group.bench_function("from_home_1024_poses", |b| {
        b.iter(|| {
            for q in &joints {
                black_box(forward_kinematics_from_home(&machine, black_box(q)).ok());
            }
        });
    });
    group.throughput(Throughput::Elements(trajectory.len() as u64 - 1));
    group.bench_function("warm_1khz_trajectory_1999_steps", |b| {
        b.iter(|| {
            for k in 1..trajectory.len() {
                black_box(
                    forward_kinematics(
                        &machine,
                        black_box(&trajectory_joints[k]),
                        &trajectory[k - 1],
                    )
                    .ok(),
                );
            }
        });
    });
    group.bench_function("tracked_1khz_trajectory_1999_steps", |b| {
        b.iter(|| {
            let mut tracker = trislide::tracking::Tracker::new(
                &machine,
                trajectory[0],
                trislide::tracking::TrackOptions::default(),
            );
            for q in &trajectory_joints[1..] {
                black_box(tracker.step(black_box(q)).ok());
            }
        });
    });
    group.finish();
}

fn bench_assembly_modes(c: &mut Criterion) {
    let machine = Platform::paper_optimum();
    let poses = random_poses(&machine);
    let joints: Vec<JointVector> = poses
        .iter()
        .take(64)
        .map(|p| joint_vector(&machine, p).expect("reachable"))
        .collect();
    let mut group = c.benchmark_group("fk");
    group.throughput(Throughput::Elements(joints.len() as u64));
    group.bench_function("all_assembly_modes_64_joint_vectors", |b| {
        b.iter(|| {
            for q in &joints {
                black_box(trislide::assembly_modes::assembly_modes(&machine, q, &Pose::HOME).ok());
            }
        });
    });
    group.finish();
}

criterion_group!(benches, bench_ik, bench_fk, bench_assembly_modes);
criterion_main!(benches);
