//! Calibration speed: 50 measured poses, 30 parameters (the paper optimum with its slideways,
//! joints and offsets moved by a millimetre or so), and the same poses seen as three targets
//! each by a tracker in its own frame (39 parameters, the poses fitted inside). Target: under
//! 100 ms.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use trislide::calibration::{
    CalibrationOptions, Measurement, MeasurementFrame, Measurements, TargetMeasurement, calibrate,
};
use trislide::math::Vector3;
use trislide::{JointVector, Limits, Platform, Pose, is_reachable, joint_vector};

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
    // The first 50 of a deterministic sequence of poses that the machine as built reaches.
    let measurements: Vec<Measurement> = (0..)
        .map(|k| {
            let t = f64::from(k);
            Pose::from_mm_deg([
                90.0 * (0.7 * t).sin(),
                80.0 * (1.1 * t).cos(),
                60.0 * (1.3 * t).sin(),
                10.0 * (0.9 * t).cos(),
                10.0 * (1.7 * t).sin(),
                18.0 * (0.5 * t).cos(),
            ])
        })
        .filter(|pose| is_reachable(&as_built, pose))
        .take(50)
        .map(|pose| Measurement {
            readings: joint_vector(&as_built, &pose).expect("readings"),
            pose,
        })
        .collect();
    // Target mode in a free frame: three targets per pose seen by a tracker 2 m away, turned
    // 30° about z; 21 + 3 + 6 + 9 = 39 parameters and 50 poses fitted inside.
    let tracker = trislide::math::rotation_from_euler(0.0, 0.0, 30f64.to_radians());
    let origin = Vector3::new(2.0, -0.5, 0.1);
    let targets = [
        ("A", Vector3::new(0.15, 0.05, 0.08)),
        ("B", Vector3::new(-0.12, 0.10, 0.06)),
        ("C", Vector3::new(0.0, -0.16, 0.10)),
    ];
    let rows: Vec<TargetMeasurement> = measurements
        .iter()
        .flat_map(|m| {
            let at = m.pose.origin(as_built.home_height());
            let r = m.pose.rotation();
            targets.iter().map(move |(name, t)| TargetMeasurement {
                readings: m.readings,
                target: (*name).to_owned(),
                position: tracker.transpose() * (at + r * t - origin),
            })
        })
        .collect();
    let free = CalibrationOptions {
        frame: MeasurementFrame::Free,
        ..CalibrationOptions::default()
    };
    if let Err(e) = calibrate(&nominal, Measurements::Targets(&rows), &free) {
        panic!("{e}");
    }
    c.bench_function(
        "calibration/target_mode_free_frame_50_poses_39_parameters",
        |b| {
            b.iter(|| {
                black_box(calibrate(&nominal, Measurements::Targets(black_box(&rows)), &free).ok())
            });
        },
    );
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
