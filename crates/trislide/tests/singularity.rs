//! Singularity analysis against configurations whose singularity is known.

#![allow(clippy::unwrap_used, clippy::expect_used)]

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
