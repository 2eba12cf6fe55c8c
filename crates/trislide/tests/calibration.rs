//! Calibration from measured poses: a machine with known errors, measured at random reachable
//! poses with noise, identified from the nominal machine.

use rand::{Rng, SeedableRng, rngs::StdRng};
use trislide::calibration::{
    CalibrationOptions, Measurement, MeasurementFrame, Measurements, TargetMeasurement, calibrate,
};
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
    let c = calibrate(
        &nominal,
        Measurements::Poses(&measurements),
        &CalibrationOptions::default(),
    )
    .unwrap();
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
    let error = calibrate(
        &nominal,
        Measurements::Poses(&[one; 4]),
        &CalibrationOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        error.contains("4 measurements") && error.contains("30 parameters"),
        "{error}"
    );
    // Ten measurements at one pose: a singular identification, said with the numbers.
    let error = calibrate(
        &nominal,
        Measurements::Poses(&[one; 10]),
        &CalibrationOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        error.contains("singular") && error.contains("10 poses") && error.contains("beyond the 3"),
        "{error}"
    );
    let mut bad = vec![one; 10];
    bad[7].pose.z = f64::NAN;
    let error = calibrate(
        &nominal,
        Measurements::Poses(&bad),
        &CalibrationOptions::default(),
    )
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
    let with_plan = calibrate(&nominal, Measurements::Poses(&measure(&planned)), &options).unwrap();
    let with_random =
        calibrate(&nominal, Measurements::Poses(&measure(&random)), &options).unwrap();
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

/// The frame SPEC.md gives `{P}` from three joint centres, computed here independently of the
/// library: the circumcentre solved as the point of their plane equidistant from all three.
fn joint_frame(p: &[Vector3; 3]) -> (trislide::math::Matrix3, Vector3) {
    let mut normal = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
    if normal.z < 0.0 {
        normal = -normal;
    }
    // |c - p0|² = |c - p1|² = |c - p2|² and (c - p0)·n = 0: three linear equations.
    let rows = trislide::math::Matrix3::from_rows(&[
        (2.0 * (p[1] - p[0])).transpose(),
        (2.0 * (p[2] - p[0])).transpose(),
        normal.transpose(),
    ]);
    let rhs = Vector3::new(
        p[1].norm_squared() - p[0].norm_squared(),
        p[2].norm_squared() - p[0].norm_squared(),
        normal.dot(&p[0]),
    );
    let centre = rows.lu().solve(&rhs).expect("three joints span a plane");
    let x = (p[0] - centre).normalize();
    let axes = trislide::math::Matrix3::from_columns(&[x, normal.cross(&x), normal]);
    (axes, centre)
}

/// The machine as built, described in the frame of its own joint centres (the frame target
/// mode identifies it in), and the map of a point of its `{P}` into that frame.
fn in_joint_frame(g: &ExplicitGeometry) -> (ExplicitGeometry, impl Fn(Vector3) -> Vector3) {
    let (axes, centre) = joint_frame(&g.platform_joints);
    let local = move |p: Vector3| axes.transpose() * (p - centre);
    let mut canonical = *g;
    canonical.platform_joints = g.platform_joints.map(local);
    (canonical, local)
}

/// A rigid transform from {M} to {B}: roll/pitch/yaw (degrees) and translation (m).
fn frame(rpy_deg: [f64; 3], t: [f64; 3]) -> trislide::calibration::FrameTransform {
    trislide::calibration::FrameTransform {
        rotation: trislide::math::rotation_from_euler(
            rpy_deg[0].to_radians(),
            rpy_deg[1].to_radians(),
            rpy_deg[2].to_radians(),
        ),
        translation: Vector3::new(t[0], t[1], t[2]),
    }
}

/// Target rows of the machine as built at `poses` (its own `{P}`), with three targets, in the
/// frame `m_to_b` maps from, with uniform noise of `noise` m per coordinate.
fn target_rows(
    (truth, carriage, leg): (&ExplicitGeometry, [f64; 3], [f64; 3]),
    poses: &[Pose],
    targets: &[(&str, Vector3)],
    m_to_b: &trislide::calibration::FrameTransform,
    noise: f64,
    rng: &mut StdRng,
) -> Vec<TargetMeasurement> {
    let mut rows = Vec::new();
    for pose in poses {
        let readings = readings_of(truth, carriage, leg, pose);
        let origin = pose.origin(truth.home_height);
        for (name, t) in targets {
            let in_b = origin + pose.rotation() * t;
            let mut in_m = m_to_b.rotation.transpose() * (in_b - m_to_b.translation);
            for a in 0..3 {
                in_m[a] += rng.random_range(-noise..noise) * 3f64.sqrt();
            }
            rows.push(TargetMeasurement {
                readings,
                target: (*name).to_owned(),
                position: in_m,
            });
        }
    }
    rows
}

const TARGETS: [(&str, [f64; 3]); 3] = [
    ("A", [0.15, 0.05, 0.08]),
    ("B", [-0.12, 0.10, 0.06]),
    ("C", [0.0, -0.16, 0.10]),
];

fn targets() -> Vec<(&'static str, Vector3)> {
    TARGETS
        .iter()
        .map(|(n, t)| (*n, Vector3::new(t[0], t[1], t[2])))
        .collect()
}

/// Target mode with three targets, in {B} and in a free frame: the identified machine, in
/// the frame of its joint centres, reads as the machine as built does in that frame; the
/// targets are found within a few standard deviations; the frame is found.
#[test]
fn target_mode_identifies_the_machine_its_targets_and_the_frame() {
    let nominal = Platform::paper_optimum();
    for (seed, free) in [(21, false), (22, true)] {
        let mut rng = StdRng::seed_from_u64(seed);
        let (truth, carriage, leg) = as_built(&nominal, &mut rng);
        let tracker = if free {
            frame([1.5, -2.0, 35.0], [2.1, -1.3, 0.4])
        } else {
            frame([0.0; 3], [0.0; 3])
        };
        let poses = random_poses(&mut rng, 40, &nominal);
        let rows = target_rows(
            (&truth, carriage, leg),
            &poses,
            &targets(),
            &tracker,
            1e-5,
            &mut rng,
        );
        let options = CalibrationOptions {
            frame: if free {
                MeasurementFrame::Free
            } else {
                MeasurementFrame::Base
            },
            ..CalibrationOptions::default()
        };
        let c = calibrate(&nominal, Measurements::Targets(&rows), &options).unwrap();
        let (before, after) = (c.target_before.unwrap(), c.target_after.unwrap());
        eprintln!(
            "free {free}: targets before {before:?} after {after:?}, joints after {:?}, \
             {} iterations, condition {:.3e}, held {:?}",
            c.after, c.iterations, c.condition, c.unidentifiable
        );
        assert!(before.rms > 1e-4, "{before:?}");
        assert!(after.rms < 3e-5 && after.worst < 1e-4, "{after:?}");
        assert_eq!(c.row_residuals.len(), rows.len());
        assert_eq!(c.targets.len(), 3);

        let (canonical, local) = in_joint_frame(&truth);
        // The identified joints lie in the plane z = 0 of {P}, joint 1 on its x axis.
        assert!(c.geometry.platform_joints.iter().all(|p| p.z.abs() < 1e-12));
        assert!(c.geometry.platform_joints[0].y.abs() < 1e-12);
        if free {
            // The base and the frame move together: six more combinations held, all base
            // parameters; the written machine's {B} is the nominal one to build errors.
            assert_eq!(c.unidentifiable.len(), 9, "{:?}", c.unidentifiable);
            assert!(c.unidentifiable.iter().all(|n| !n.starts_with("frame")));
            assert_frame_near(&c.frame.unwrap(), &tracker, truth.home_height);
        } else {
            assert_eq!(c.unidentifiable.len(), 3, "{:?}", c.unidentifiable);
            // In {B} the joints and the targets, in the joint frame, are the true ones.
            for (want, got) in canonical
                .platform_joints
                .iter()
                .zip(&c.geometry.platform_joints)
            {
                assert!((want - got).norm() < 1e-4, "joint {got} vs {want}");
            }
            for (t, (name, position)) in c.targets.iter().zip(targets()) {
                assert_eq!(t.name, name);
                let want = local(position);
                for a in 0..3 {
                    assert!(t.std_dev[a] > 0.0);
                    assert!(
                        (t.position[a] - want[a]).abs() < 5.0 * t.std_dev[a] + 1e-6,
                        "target {name}: {} vs {want} (σ {})",
                        t.position,
                        t.std_dev
                    );
                }
            }
        }
        // At fresh poses the identified machine reads as the machine as built in the frame of
        // its joints (in a free frame: at the same placements seen from the tracker).
        let fresh = random_poses(&mut rng, 30, &nominal);
        let (mut worst, mut nominal_worst): (f64, f64) = (0.0, 0.0);
        for pose in &fresh {
            let want = readings_of(&canonical, carriage, leg, pose).to_array();
            let placement =
                trislide::kinematics::inverse::Placement::from_pose(pose, truth.home_height);
            // The same placement as the tracker sees it, and back through the identified
            // frame.
            let seen = trislide::kinematics::inverse::Placement {
                origin: tracker.rotation.transpose() * (placement.origin - tracker.translation),
                rotation: tracker.rotation.transpose() * placement.rotation,
            };
            let f = c.frame.unwrap_or(tracker);
            let ours = trislide::kinematics::inverse::Placement {
                origin: f.rotation * seen.origin + f.translation,
                rotation: f.rotation * seen.rotation,
            }
            .to_pose(truth.home_height);
            let got = readings_of(&c.geometry, c.carriage_offsets, c.leg_offsets, &ours).to_array();
            let plain =
                readings_of(nominal.explicit_geometry(), [0.0; 3], [0.0; 3], pose).to_array();
            for k in 0..6 {
                worst = worst.max((got[k] - want[k]).abs());
                nominal_worst = nominal_worst.max((plain[k] - want[k]).abs());
            }
        }
        eprintln!("fresh: identified {worst:e} m, nominal {nominal_worst:e} m");
        assert!(worst < 6e-5, "identified machine off by {worst} m");
        assert!(nominal_worst > 1e-3, "nominal off by {nominal_worst} m");
        let machine = c.machine(&trislide::Machine::paper_optimum()).unwrap();
        assert!(trislide::is_reachable(&machine.platform, &Pose::HOME));
    }
}

/// The identified frame is the true one to build errors: within 0.6° and, where the
/// platform is (its lever arm to the tracker makes the frame's origin move further), 6 mm.
fn assert_frame_near(
    got: &trislide::calibration::FrameTransform,
    want: &trislide::calibration::FrameTransform,
    home_height: f64,
) {
    let turn = got.rotation * want.rotation.transpose();
    let angle = ((turn.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    assert!(
        angle.to_degrees() < 0.6,
        "frame off by {}°",
        angle.to_degrees()
    );
    let home = Vector3::new(0.0, 0.0, home_height);
    let seen = want.rotation.transpose() * (home - want.translation);
    let error = (got.apply(&seen) - home).norm();
    assert!(error < 6e-3, "the frame puts home {error} m off");
}

/// Pose mode in a free frame: the tracker's own frame is identified with the machine, the
/// base and frame combination held by base parameters, and the identified machine with its
/// frame reads as the true one at fresh poses seen by the tracker.
#[test]
fn pose_mode_in_a_free_frame() {
    let nominal = Platform::paper_optimum();
    let mut rng = StdRng::seed_from_u64(31);
    let (truth, carriage, leg) = as_built(&nominal, &mut rng);
    let tracker = frame([-3.0, 2.0, -120.0], [-1.5, 2.4, -0.3]);
    let seen = |pose: &Pose| -> Pose {
        let o = pose.origin(truth.home_height);
        let origin = tracker.rotation.transpose() * (o - tracker.translation);
        let r = tracker.rotation.transpose() * pose.rotation();
        let (roll, pitch, yaw) = trislide::math::euler_from_rotation(&r);
        Pose::new(origin.x, origin.y, origin.z, roll, pitch, yaw)
    };
    let measurements: Vec<Measurement> = random_poses(&mut rng, 50, &nominal)
        .iter()
        .map(|pose| {
            let mut p = seen(pose).to_mm_deg();
            for (k, v) in p.iter_mut().enumerate() {
                let s = if k < 3 { 0.01 } else { 0.001 };
                *v += rng.random_range(-s..s) * 3f64.sqrt();
            }
            Measurement {
                readings: readings_of(&truth, carriage, leg, pose),
                pose: Pose::from_mm_deg(p),
            }
        })
        .collect();
    let options = CalibrationOptions {
        frame: MeasurementFrame::Free,
        ..CalibrationOptions::default()
    };
    let c = calibrate(&nominal, Measurements::Poses(&measurements), &options).unwrap();
    eprintln!(
        "before {:?} after {:?} held {:?} condition {:.3e}",
        c.before, c.after, c.unidentifiable, c.condition
    );
    assert!(c.after.rms < 3e-5, "{:?}", c.after);
    assert_eq!(c.unidentifiable.len(), 9, "{:?}", c.unidentifiable);
    assert!(c.unidentifiable.iter().all(|n| !n.starts_with("frame")));
    assert_frame_near(&c.frame.unwrap(), &tracker, truth.home_height);
    let mut worst: f64 = 0.0;
    for pose in &random_poses(&mut rng, 30, &nominal) {
        let want = readings_of(&truth, carriage, leg, pose).to_array();
        let ours = c.pose_in_base(&seen(pose), truth.home_height, false);
        let got = readings_of(&c.geometry, c.carriage_offsets, c.leg_offsets, &ours).to_array();
        for k in 0..6 {
            worst = worst.max((got[k] - want[k]).abs());
        }
    }
    eprintln!("fresh: identified {worst:e} m");
    assert!(worst < 5e-5, "identified machine off by {worst} m");
}

/// Rows no nearby machine explains are named; too few target rows are refused with the
/// numbers.
#[test]
fn rows_far_from_any_nearby_machine_are_named() {
    let nominal = Platform::paper_optimum();
    let mut rng = StdRng::seed_from_u64(41);
    let poses = random_poses(&mut rng, 12, &nominal);
    let mut measurements: Vec<Measurement> = poses
        .iter()
        .map(|pose| Measurement {
            readings: trislide::joint_vector(&nominal, pose).unwrap(),
            pose: *pose,
        })
        .collect();
    // A pose given in millimetres where metres were meant, and readings of another pose.
    measurements[4].pose.x *= 1000.0;
    measurements[9].readings = measurements[2].readings;
    let options = CalibrationOptions::default();
    let far = trislide::calibration::far_measurements(
        &nominal,
        Measurements::Poses(&measurements),
        &options,
    )
    .unwrap();
    let indices: Vec<usize> = far.iter().map(|f| f.index).collect();
    assert_eq!(indices, vec![4, 9], "{far:?}");
    assert!(far[0].deviation > 1.0);
    let error = calibrate(&nominal, Measurements::Poses(&measurements), &options)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("measurement 5") && error.contains("unreachable on any nearby machine"),
        "{error}"
    );
    // Target rows whose readings the nominal machine cannot assemble at.
    let mut rows = target_rows(
        (nominal.explicit_geometry(), [0.0; 3], [0.0; 3]),
        &poses,
        &targets(),
        &frame([0.0; 3], [0.0; 3]),
        1e-9,
        &mut rng,
    );
    for row in &mut rows[6..9] {
        row.readings.leg = [5.0; 3];
    }
    let far =
        trislide::calibration::far_measurements(&nominal, Measurements::Targets(&rows), &options)
            .unwrap();
    assert_eq!(
        far.iter().map(|f| f.index).collect::<Vec<_>>(),
        vec![6, 7, 8],
        "{far:?}"
    );
    assert!(
        far.iter()
            .all(|f| f.deviation.is_infinite() && f.reason.contains("l1 reads 5000.0 mm")),
        "{far:?}"
    );
    let error = calibrate(&nominal, Measurements::Targets(&rows[..9]), &options)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("9 target rows") && error.contains("parameters"),
        "{error}"
    );
}
