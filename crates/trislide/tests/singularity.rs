//! Singularity analysis against configurations whose singularity is known.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use trislide::singularity::{SingularityKind, singularity};
use trislide::workspace::dexterity;
use trislide::{Platform, Pose};

#[test]
fn home_is_regular_and_agrees_with_dexterity() {
    let machine = Platform::paper_optimum();
    let s = singularity(&machine, &Pose::HOME).unwrap();
    assert_eq!(s.kind, SingularityKind::Regular);
    assert!(s.determinant.abs() > 1e-6);
    let (k, inverse) = dexterity(&machine, &Pose::HOME).unwrap();
    assert!((s.condition - k).abs() < 1e-9 * k);
    assert!((s.inverse_condition - inverse).abs() < 1e-12);
    // The weakest motion needs joint rates of exactly the smallest singular value.
    let norm: f64 = s.weakest_rates.iter().map(|r| r * r).sum::<f64>().sqrt();
    assert!((norm - s.smallest_singular_value).abs() < 1e-9);
}

/// Platform flat in the slideways' plane: every row of J lies in the (v_x, v_y, ω_z) space,
/// so heave, roll and pitch need no joint motion: a parallel singularity whose uncontrolled
/// motion has no v_x, v_y or ω_z.
#[test]
fn flat_platform_is_a_parallel_singularity() {
    let machine = Platform::paper_optimum();
    let s = singularity(&machine, &Pose::new(0.0, 0.0, -0.55, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(s.kind, SingularityKind::Parallel);
    assert!(
        s.weakest_rates.iter().all(|r| r.abs() < 1e-9),
        "{:?}",
        s.weakest_rates
    );
    let m = s.weakest_motion;
    assert!(m.linear.x.abs() < 1e-9 && m.linear.y.abs() < 1e-9 && m.angular.z.abs() < 1e-9);
    // Approaching it, the distance to the singularity falls towards zero.
    let mut last = f64::INFINITY;
    for z in [-0.3, -0.45, -0.5, -0.54, -0.549] {
        let d = singularity(&machine, &Pose::new(0.0, 0.0, z, 0.0, 0.0, 0.0))
            .unwrap()
            .inverse_condition;
        assert!(d < last, "z {z}: {d} >= {last}");
        last = d;
    }
    assert!(last < 1e-2);
}

/// A leg of zero length has lost its direction: a serial singularity of that leg.
#[test]
fn zero_leg_is_a_serial_singularity() {
    let machine = Platform::paper_optimum();
    // Joint 1 (at x = r_p = 0.2) onto slideway 1's axis (x = 0.35, z = 0): shift by
    // (0.15, 0, -0.55).
    let s = singularity(&machine, &Pose::new(0.15, 0.0, -0.55, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(s.kind, SingularityKind::Serial(vec![1]));
}

#[test]
fn nullity_counts_the_uncontrolled_motions() {
    let machine = Platform::paper_optimum();
    assert_eq!(singularity(&machine, &Pose::HOME).unwrap().nullity, 0);
    // Flat in the slideways' plane: heave, roll and pitch are all free.
    let flat = singularity(&machine, &Pose::new(0.0, 0.0, -0.55, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(flat.nullity, 3);
}

/// Chasles' screw of a twist built from a known screw: rotation about the vertical line
/// through (1, 0, 0) with 0.1 m per radian of travel.
#[test]
fn screw_of_a_twist_is_its_axis_point_and_pitch() {
    use trislide::Twist;
    use trislide::singularity::ScrewMotion;
    let axis = nalgebra::Vector3::new(0.0, 0.0, 2.0);
    let point = nalgebra::Vector3::new(1.0, 0.0, 0.0);
    let origin = nalgebra::Vector3::new(0.0, 0.0, 0.5);
    // v(origin) = ω × (origin - point) + pitch ω.
    let twist = Twist {
        linear: axis.cross(&(origin - point)) + axis * 0.1,
        angular: axis,
    };
    match ScrewMotion::of_twist(&twist, &origin, 0.2) {
        ScrewMotion::Screw {
            axis: a,
            point: p,
            pitch,
        } => {
            assert!((a - nalgebra::Vector3::z()).norm() < 1e-12);
            assert!((pitch - 0.1).abs() < 1e-12);
            // The axis point nearest the origin: (1, 0, 0.5).
            assert!(
                (p - nalgebra::Vector3::new(1.0, 0.0, 0.5)).norm() < 1e-12,
                "{p}"
            );
        }
        other => panic!("{other:?}"),
    }
    let slide = Twist {
        linear: nalgebra::Vector3::new(0.0, 3.0, 0.0),
        angular: nalgebra::Vector3::zeros(),
    };
    assert_eq!(
        ScrewMotion::of_twist(&slide, &origin, 0.2),
        ScrewMotion::Translation {
            direction: nalgebra::Vector3::y()
        }
    );
}

/// A vertical x-z slice through the flat-platform singularity: the distance falls to zero on
/// the row z = -550 mm, det J changes sign across it, and on reachable points the map is the
/// dexterity measure.
#[test]
fn singularity_map_shows_the_singular_locus() {
    use trislide::singularity::{Plane, Slice, singularity_map};
    let machine = Platform::paper_optimum();
    let slice = Slice {
        plane: Plane::XZ,
        at: 0.0,
        orientation: [0.0; 3],
        first: [-0.1, 0.1],
        second: [-0.7, 0.1],
        step: 0.025,
    };
    let map = singularity_map(&machine, &slice).unwrap();
    assert_eq!(map.len(), 9 * 33);
    for s in &map {
        if (s.pose.z + 0.55).abs() < 1e-9 && s.pose.x.abs() < 1e-9 {
            assert!(s.inverse_condition < 1e-9, "{s:?}");
        }
        if s.reachable {
            let (_, d) = dexterity(&machine, &s.pose).unwrap();
            assert!((d - s.inverse_condition).abs() < 1e-12);
        }
    }
    let det_at = |z: f64| {
        map.iter()
            .find(|s| (s.pose.z - z).abs() < 1e-9 && s.pose.x.abs() < 1e-9)
            .unwrap()
            .determinant
    };
    assert!(det_at(-0.5) * det_at(-0.6) < 0.0);
    assert!(map.iter().any(|s| s.reachable) && map.iter().any(|s| !s.reachable));
    // Bad slices are errors, not panics.
    assert!(singularity_map(&machine, &Slice { step: 0.0, ..slice }).is_err());
    assert!(
        singularity_map(
            &machine,
            &Slice {
                at: f64::NAN,
                ..slice
            }
        )
        .is_err()
    );
    assert!(
        singularity_map(
            &machine,
            &Slice {
                step: 1e-6,
                ..slice
            }
        )
        .is_err()
    );
}
