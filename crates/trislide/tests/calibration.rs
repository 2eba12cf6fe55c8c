//! Calibration from measured poses: a machine with known errors, measured at random reachable
//! poses with noise, identified from the nominal machine.

use rand::{Rng, SeedableRng, rngs::StdRng};
use trislide::calibration::{CalibrationOptions, Measurement, calibrate};
use trislide::math::Vector3;
use trislide::{ExplicitGeometry, Platform, Pose};

/// What the machine of `geometry` with these reading offsets reads at `pose`.
fn readings_of(
    geometry: &ExplicitGeometry,
    carriage: [f64; 3],
    leg: [f64; 3],
    pose: &Pose,
) -> trislide::JointVector {
    let platform = Platform::from_explicit("as-built", *geometry, trislide::Limits::default())
        .and_then(|p| {
            p.with_reading_offsets(trislide::JointVector {
                slide: carriage,
                leg,
            })
        })
        .expect("the machine as built is valid");
    trislide::joint_vector(&platform, pose).expect("finite readings")
}

/// The machine as built: slideways up to 2 mm and 0.3° off, joints up to 2 mm, offsets 1 mm.
fn as_built(nominal: &Platform, rng: &mut StdRng) -> (ExplicitGeometry, [f64; 3], [f64; 3]) {
    let mut g = *nominal.explicit_geometry();
    let mut shift = |scale: f64| {
        Vector3::new(
            rng.random_range(-scale..scale),
            rng.random_range(-scale..scale),
            rng.random_range(-scale..scale),
        )
    };
    for i in 0..3 {
        let start = g.slideway_starts[i] + shift(0.002);
        let along = (g.slideway_ends[i] - g.slideway_starts[i]).norm();
        let u = (g.slideway_ends[i] - g.slideway_starts[i]).normalize();
        let turned = (u + shift(0.3f64.to_radians())).normalize();
        g.slideway_starts[i] = start;
        g.slideway_ends[i] = start + turned * along;
        g.platform_joints[i] += shift(0.002);
    }
    let offsets = |rng: &mut StdRng| std::array::from_fn(|_| rng.random_range(-0.001..0.001));
    let carriage = offsets(rng);
    let leg = offsets(rng);
    (g, carriage, leg)
}

fn random_poses(rng: &mut StdRng, n: usize, nominal: &Platform) -> Vec<Pose> {
    let mut poses = Vec::new();
    while poses.len() < n {
        let pose = Pose::from_mm_deg([
            rng.random_range(-100.0..100.0),
            rng.random_range(-90.0..90.0),
            rng.random_range(-70.0..70.0),
            rng.random_range(-12.0..12.0),
            rng.random_range(-12.0..12.0),
            rng.random_range(-20.0..20.0),
        ]);
        if trislide::is_reachable(nominal, &pose) {
            poses.push(pose);
        }
    }
    poses
}

#[test]
fn the_identified_machine_reads_as_the_machine_as_built() {
    let nominal = Platform::paper_optimum();
    let mut rng = StdRng::seed_from_u64(16);
    let (truth, carriage, leg) = as_built(&nominal, &mut rng);
    let noise_mm = 0.01;
    let noise_deg = 0.001;
    let measurements: Vec<Measurement> = random_poses(&mut rng, 50, &nominal)
        .into_iter()
        .map(|pose| {
            let readings = readings_of(&truth, carriage, leg, &pose);
            let mut p = pose.to_mm_deg();
            for (k, v) in p.iter_mut().enumerate() {
                let s = if k < 3 { noise_mm } else { noise_deg };
                *v += rng.random_range(-s..s) * 3f64.sqrt();
            }
            Measurement {
                readings,
                pose: Pose::from_mm_deg(p),
            }
        })
        .collect();
    let c = calibrate(&nominal, &measurements, &CalibrationOptions::default()).unwrap();
    // The nominal machine is millimetres off; the identified one reads like the true one to a
    // few times the noise at fresh poses.
    eprintln!(
        "before {:?} after {:?} iterations {} condition {:.3e} held {:?}",
        c.before, c.after, c.iterations, c.condition, c.unidentifiable
    );
    assert!(c.before.rms > 5e-4, "{:?}", c.before);
    assert!(c.after.rms < 3e-5, "{:?}", c.after);
    let fresh = random_poses(&mut rng, 30, &nominal);
    let mut worst: f64 = 0.0;
    let mut nominal_worst: f64 = 0.0;
    for pose in &fresh {
        let want = readings_of(&truth, carriage, leg, pose).to_array();
        let got = readings_of(&c.geometry, c.carriage_offsets, c.leg_offsets, pose).to_array();
        let plain = readings_of(nominal.explicit_geometry(), [0.0; 3], [0.0; 3], pose).to_array();
        for k in 0..6 {
            worst = worst.max((got[k] - want[k]).abs());
            nominal_worst = nominal_worst.max((plain[k] - want[k]).abs());
        }
    }
    eprintln!("fresh: identified {worst:e} m, nominal {nominal_worst:e} m");
    assert!(
        worst < 5e-5,
        "identified machine off by {worst} m at fresh poses"
    );
    assert!(
        nominal_worst > 1e-3,
        "the nominal machine is off by {nominal_worst} m"
    );
    // A slideway's shift along itself is its carriage's zero: held and named, one per leg.
    assert_eq!(c.unidentifiable.len(), 3, "{:?}", c.unidentifiable);
    for i in 1..=3 {
        assert!(
            c.unidentifiable
                .contains(&format!("slideway{i}_start_along")),
            "{:?}",
            c.unidentifiable
        );
    }
    // The identified joints lie within a few standard deviations of the truth.
    for (i, joint) in truth.platform_joints.iter().enumerate() {
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            let p = c
                .parameters
                .iter()
                .find(|p| p.name == format!("joint{}_{name}", i + 1))
                .unwrap();
            assert!(!p.held && p.std_dev > 0.0);
            assert!(
                (p.value - joint[axis]).abs() < 5.0 * p.std_dev + 1e-6,
                "{p:?} vs {}",
                joint[axis]
            );
        }
    }
    assert!(c.condition.is_finite() && c.condition > 1.0);
}

#[test]
fn too_few_or_bad_measurements_are_refused() {
    let nominal = Platform::paper_optimum();
    let one = Measurement {
        readings: trislide::joint_vector(&nominal, &Pose::HOME).unwrap(),
        pose: Pose::HOME,
    };
    let error = calibrate(&nominal, &[one; 4], &CalibrationOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("4 measurements") && error.contains("30 parameters"),
        "{error}"
    );
    let mut bad = vec![one; 10];
    bad[7].pose.z = f64::NAN;
    let error = calibrate(&nominal, &bad, &CalibrationOptions::default())
        .unwrap_err()
        .to_string();
    assert!(error.contains("measurement 8"), "{error}");
}

/// Planned poses condition the identification better than as many random ones.
#[test]
fn planned_poses_condition_the_identification_better_than_random_ones() {
    let nominal = Platform::paper_optimum();
    let mut rng = StdRng::seed_from_u64(3);
    let (truth, carriage, leg) = as_built(&nominal, &mut rng);
    let measure = |poses: &[Pose]| -> Vec<Measurement> {
        poses
            .iter()
            .map(|pose| Measurement {
                readings: readings_of(&truth, carriage, leg, pose),
                pose: *pose,
            })
            .collect()
    };
    let planned = trislide::calibration::plan_poses(&nominal, 40, 600).unwrap();
    assert_eq!(planned.len(), 40);
    assert!(planned.iter().all(|p| trislide::is_reachable(&nominal, p)));
    let random = random_poses(&mut rng, 40, &nominal);
    let options = CalibrationOptions::default();
    let with_plan = calibrate(&nominal, &measure(&planned), &options).unwrap();
    let with_random = calibrate(&nominal, &measure(&random), &options).unwrap();
    eprintln!(
        "condition: planned {:.1}, random {:.1}",
        with_plan.condition, with_random.condition
    );
    assert!(
        with_plan.condition < with_random.condition,
        "planned {} random {}",
        with_plan.condition,
        with_random.condition
    );
    assert!(trislide::calibration::plan_poses(&nominal, 3, 100).is_err());
}

/// Reading offsets: the IK adds them, the FK and the assembly modes take them off, and a
/// description keeps them.
#[test]
fn reading_offsets_are_added_by_ik_and_taken_off_by_fk() {
    let plain = Platform::paper_optimum();
    let offsets = trislide::JointVector::from_mm([0.7, -0.4, 1.1, -0.9, 0.3, 0.6]);
    let shifted = plain.clone().with_reading_offsets(offsets).unwrap();
    let pose = Pose::from_mm_deg([20.0, -10.0, 30.0, 5.0, -3.0, 10.0]);
    let q0 = trislide::inverse_kinematics(&plain, &pose)
        .unwrap()
        .joints
        .to_array();
    let q = trislide::inverse_kinematics(&shifted, &pose)
        .unwrap()
        .joints;
    let fast = trislide::joint_vector(&shifted, &pose).unwrap().to_array();
    for k in 0..6 {
        assert!((q.to_array()[k] - q0[k] - offsets.to_array()[k]).abs() < 1e-15);
        assert!((fast[k] - q.to_array()[k]).abs() < 1e-12);
    }
    let fk = trislide::forward_kinematics_from_home(&shifted, &q).unwrap();
    assert!(
        (fk.pose
            .to_array()
            .iter()
            .zip(pose.to_array())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max))
            < 1e-10
    );
    let modes = trislide::assembly_modes::assembly_modes(&shifted, &q, &Pose::HOME).unwrap();
    assert!((modes[0].pose.x - pose.x).abs() < 1e-9 && modes[0].residual < 1e-9);
    // The description writes and reads them.
    let mut machine = trislide::Machine::paper_optimum();
    machine.platform = shifted;
    let text = machine.to_toml();
    assert!(
        text.contains("[offsets]") && text.contains("carriage_offsets_mm"),
        "{text}"
    );
    let again = trislide::Machine::from_toml_str(&text).unwrap();
    assert_eq!(again.platform.reading_offsets(), &offsets);
    let bad = text.replace("[offsets]", "[offsets]\nsome_key = 1");
    assert!(trislide::Machine::from_toml_str(&bad).is_err());
    assert!(
        plain
            .with_reading_offsets(trislide::JointVector::from_mm([
                f64::NAN,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0
            ]))
            .is_err()
    );
}
