//! Calibration speed: 50 measured poses, 30 parameters (the paper optimum with its slideways,
//! joints and offsets moved by a millimetre or so). Target: under 100 ms.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use trislide::calibration::{CalibrationOptions, Measurement, Measurements, calibrate};
use trislide::math::Vector3;
use trislide::{JointVector, Limits, Platform, Pose, joint_vector};

fn bench_calibration(c: &mut Criterion) {
    let nominal = Platform::paper_optimum();
    let mut truth = *nominal.explicit_geometry();
    for i in 0..3 {
        let k = i as f64;
        let wobble = Vector3::new((k + 1.0).sin(), (k + 2.0).cos(), (k + 3.0).sin()) * 0.0015;
        truth.slideway_starts[i] += wobble;
        truth.slideway_ends[i] += wobble.yzx() * 0.8;
        truth.platform_joints[i] -= wobble.zxy();
    }
    let as_built = Platform::from_explicit("as-built", truth, Limits::default())
        .and_then(|p| {
            p.with_reading_offsets(JointVector {
                slide: [0.8e-3, -0.5e-3, 0.3e-3],
                leg: [-0.6e-3, 0.9e-3, 0.2e-3],
            })
        })
        .expect("a valid machine");
    let measurements: Vec<Measurement> = (0..50)
        .map(|k| {
            let t = k as f64;
            let pose = Pose::from_mm_deg([
                90.0 * (0.7 * t).sin(),
                80.0 * (1.1 * t).cos(),
                60.0 * (1.3 * t).sin(),
                10.0 * (0.9 * t).cos(),
                10.0 * (1.7 * t).sin(),
                18.0 * (0.5 * t).cos(),
            ]);
            Measurement {
                readings: joint_vector(&as_built, &pose).expect("readings"),
                pose,
            }
        })
        .collect();
    c.bench_function("calibration/pose_mode_50_poses_30_parameters", |b| {
        b.iter(|| {
            black_box(
                calibrate(
                    &nominal,
                    Measurements::Poses(black_box(&measurements)),
                    &CalibrationOptions::default(),
                )
                .ok(),
            )
        });
    });
}

criterion_group!(benches, bench_calibration);
criterion_main!(benches);
