//! Workspace analysis against closed forms and invariants.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use trislide::math::Vector3;
use trislide::workspace::{
    Axis, AxisSearch, constant_orientation_workspace, dexterity, orientation_workspace,
    single_axis_ranges, singularity_crossing, singularity_crossings,
};
use trislide::{LimitKind, Limits, Platform, Pose, SymmetricGeometry, inverse_kinematics};

fn default_ranges() -> trislide::workspace::SingleAxisRanges {
    single_axis_ranges(&Platform::paper_optimum())
}

/// X: carriages 2 and 3 reach their ends at 135 / cos 30°; Y: carriage 1 at 135 mm
/// (SPEC.md "Workspace").
#[test]
fn x_and_y_ranges_are_the_slideway_limits() {
    let r = default_ranges();
    let x_max = 0.135 / 30f64.to_radians().cos();
    for e in [&r.axes[0].plus, &r.axes[0].minus] {
        assert!((e.extent - x_max).abs() < 1e-9, "{}", e.extent);
        assert!(e.stopped_by.iter().all(|v| v.limit.is_slide()));
        assert!(e.stopped_by.iter().all(|v| v.leg != 1));
    }
    for (e, code) in [(&r.axes[1].plus, "d1_max"), (&r.axes[1].minus, "d1_min")] {
        assert!((e.extent - 0.135).abs() < 1e-9);
        assert_eq!(e.stop_code(), code);
    }
    assert!((r.axes[0].span() * 1e3 - 311.769).abs() < 1e-3);
}

/// Z: a pure heave keeps every carriage at mid-travel and makes each leg
/// sqrt((r_s - r_p)² + (Z_h + z)²), so z stops where that reaches l_max or l_min.
#[test]
fn heave_range_is_the_leg_stroke() {
    let r = default_ranges();
    let home_leg = 0.15f64.hypot(0.55);
    let (l_min, l_max) = (home_leg - 0.165, home_leg + 0.165);
    let up = (l_max * l_max - 0.15 * 0.15).sqrt() - 0.55;
    let down = 0.55 - (l_min * l_min - 0.15 * 0.15).sqrt();
    assert!(
        (r.axes[2].plus.extent - up).abs() < 1e-9,
        "{}",
        r.axes[2].plus.extent
    );
    assert!((r.axes[2].minus.extent - down).abs() < 1e-9);
    assert!(
        r.axes[2]
            .plus
            .stopped_by
            .iter()
            .all(|v| v.limit == LimitKind::LegMax)
    );
    assert!(
        r.axes[2]
            .minus
            .stopped_by
            .iter()
            .all(|v| v.limit == LimitKind::LegMin)
    );
    assert_eq!(r.axes[2].plus.stopped_by.len(), 3);
}

/// Yaw by γ moves carriage 1 by r_p sin γ (and 2, 3 alike): it stops at
/// sin γ = 135 / 200, the legs staying within their stroke.
#[test]
fn yaw_range_is_the_slideway_limit() {
    let r = default_ranges();
    let gamma = (0.135f64 / 0.2).asin();
    assert!((r.axes[5].plus.extent - gamma).abs() < 1e-9);
    assert!((r.axes[5].minus.extent - gamma).abs() < 1e-9);
    assert_eq!(r.axes[5].plus.stopped_by.len(), 3);
}

/// Every extent is reachable and a hair beyond it is not.
#[test]
fn extents_sit_on_the_boundary() {
    let machine = Platform::paper_optimum();
    let r = single_axis_ranges(&machine);
    for range in &r.axes {
        for (sign, e) in [(1.0, &range.plus), (-1.0, &range.minus)] {
            let at = inverse_kinematics(&machine, &range.axis.pose(sign * e.extent)).unwrap();
            assert!(at.is_reachable(), "{:?}", range.axis);
            let beyond =
                inverse_kinematics(&machine, &range.axis.pose(sign * (e.extent + 1e-8))).unwrap();
            assert!(!beyond.is_reachable(), "{:?}", range.axis);
        }
    }
}

/// A longer slide range or stroke never shrinks any single-axis span.
#[test]
fn ranges_grow_with_slide_range_and_stroke() {
    let spans = |g: SymmetricGeometry| {
        single_axis_ranges(&Platform::from_geometry("t", g, Limits::default()).unwrap()).spans()
    };
    let mut previous: Option<[f64; 6]> = None;
    for s in [0.2, 0.27, 0.35, 0.45] {
        let g = SymmetricGeometry {
            slide_range: s,
            ..SymmetricGeometry::PAPER_OPTIMUM
        };
        let now = spans(g);
        if let Some(p) = previous {
            for k in 0..6 {
                assert!(
                    now[k] >= p[k] - 1e-9,
                    "slide {s}: axis {k}: {} < {}",
                    now[k],
                    p[k]
                );
            }
        }
        previous = Some(now);
    }
    let mut previous: Option<[f64; 6]> = None;
    for l in [0.2, 0.27, 0.33, 0.4] {
        // Keep l_min fixed so that a longer stroke only adds length.
        let g = SymmetricGeometry {
            leg_stroke: l,
            leg_min_length: Some(0.40),
            ..SymmetricGeometry::PAPER_OPTIMUM
        };
        let now = spans(g);
        if let Some(p) = previous {
            for k in 0..6 {
                assert!(now[k] >= p[k] - 1e-9, "stroke {l}: axis {k}");
            }
        }
        previous = Some(now);
    }
}

/// The volume of the constant-orientation workspace converges as the grid is refined.
#[test]
fn constant_orientation_volume_converges() {
    let machine = Platform::paper_optimum();
    let volumes: Vec<f64> = [0.04, 0.02, 0.01]
        .iter()
        .map(|&h| constant_orientation_workspace(&machine, [0.0; 3], h, &|_| {}).volume())
        .collect();
    let d1 = (volumes[0] - volumes[1]).abs();
    let d2 = (volumes[1] - volumes[2]).abs();
    assert!(d2 < d1, "{volumes:?}");
    assert!(d2 / volumes[2] < 0.05, "{volumes:?}");
    // The single-axis extents lie inside the box of the sampled workspace (to a cell).
    let w = constant_orientation_workspace(&machine, [0.0; 3], 0.01, &|_| {});
    let [lo, hi] = w.bounds.unwrap();
    let r = single_axis_ranges(&machine);
    for k in 0..3 {
        assert!(hi[k] >= r.axes[k].plus.extent - 0.01);
        assert!(lo[k] <= -r.axes[k].minus.extent + 0.01);
    }
    // Each point is reachable.
    for p in w.points.iter().step_by(97) {
        assert!(trislide::is_reachable(
            &machine,
            &Pose::new(p.x, p.y, p.z, 0.0, 0.0, 0.0)
        ));
    }
}

#[test]
fn orientation_workspace_holds_the_single_axis_angles() {
    let machine = Platform::paper_optimum();
    let h = 4f64.to_radians();
    let w = orientation_workspace(&machine, Vector3::zeros(), h, &|_| {});
    assert!(!w.points.is_empty());
    let [lo, hi] = w.bounds.unwrap();
    let r = single_axis_ranges(&machine);
    for (k, axis) in [Axis::Roll, Axis::Pitch, Axis::Yaw].iter().enumerate() {
        let range = &r.axes[axis.index()];
        assert!(hi[k] >= range.plus.extent - h, "{axis:?}");
        assert!(lo[k] <= -range.minus.extent + h, "{axis:?}");
    }
}

/// At home the scaled Jacobian is well conditioned; near a singular pose its inverse
/// condition number falls towards 0.
#[test]
fn dexterity_is_finite_at_home() {
    let machine = Platform::paper_optimum();
    let (k, inverse) = dexterity(&machine, &Pose::HOME).unwrap();
    assert!(k >= 1.0 && k.is_finite());
    assert!((inverse - 1.0 / k).abs() < 1e-15);
    assert!(dexterity(&machine, &Pose::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0)).is_none());
}

/// The search skips steps that the joint margins prove reachable; with an optional limit
/// that never binds it must step one by one, and both must agree.
#[test]
fn skipping_steps_changes_nothing() {
    let plain = Platform::from_geometry(
        "t",
        SymmetricGeometry::PAPER_OPTIMUM,
        Limits {
            spherical_joint_cone: Some(179.9f64.to_radians()),
            ..Limits::default()
        },
    )
    .unwrap();
    let fast = default_ranges();
    let slow = single_axis_ranges(&plain);
    for k in 0..6 {
        assert!(
            (fast.axes[k].plus.extent - slow.axes[k].plus.extent).abs() < 1e-8,
            "{k}"
        );
        assert!(
            (fast.axes[k].minus.extent - slow.axes[k].minus.extent).abs() < 1e-8,
            "{k}"
        );
        assert_eq!(fast.axes[k].plus.stop_code(), slow.axes[k].plus.stop_code());
    }
}

/// The sign of the determinant of `dq/dX` by central differences of the IK's joints (not the
/// library's Jacobian): the same sign as `det J` wherever `J` is regular.
fn difference_det_sign(machine: &Platform, axis: Axis, at: f64) -> f64 {
    let base = axis.pose(at).to_array();
    let joints = |p: [f64; 6]| {
        trislide::kinematics::joint_vector(machine, &Pose::from_array(p))
            .unwrap()
            .to_vector()
    };
    let mut d = nalgebra::Matrix6::zeros();
    for c in 0..6 {
        let (mut up, mut down) = (base, base);
        up[c] += 1e-6;
        down[c] -= 1e-6;
        let column = (joints(up) - joints(down)) / 2e-6;
        d.set_column(c, &column);
    }
    d.determinant().signum()
}

/// The default machine's pitch range goes on past a parallel singularity: the crossing is
/// where the difference Jacobian's determinant changes sign, and no other range end has one
/// (the determinant keeps home's sign at every degree or millimetre of it).
#[test]
fn the_pitch_range_passes_a_parallel_singularity_where_det_changes_sign() {
    let machine = Platform::paper_optimum();
    let ranges = single_axis_ranges(&machine);
    let crossings = singularity_crossings(&machine, &ranges);
    let home = difference_det_sign(&machine, Axis::X, 0.0);
    for (k, r) in ranges.axes.iter().enumerate() {
        for (end, (extent, sign)) in [(r.plus.extent, 1.0), (r.minus.extent, -1.0)]
            .into_iter()
            .enumerate()
        {
            let crossing = crossings[k][end];
            if r.axis == Axis::Pitch && sign > 0.0 {
                let at = crossing.expect("pitch + passes the singularity");
                assert!(
                    (at.to_degrees() - 57.53).abs() < 0.01,
                    "{}",
                    at.to_degrees()
                );
                assert!(at < extent, "inside the range");
                let before = difference_det_sign(&machine, r.axis, at - 1e-3);
                let after = difference_det_sign(&machine, r.axis, at + 1e-3);
                assert_eq!(before, home);
                assert_eq!(after, -home, "past the crossing");
                continue;
            }
            assert_eq!(crossing, None, "{:?} {sign}", r.axis);
            let unit = if r.axis.is_angle() {
                1f64.to_radians()
            } else {
                1e-3
            };
            let mut s = 0.0;
            while s < extent - unit {
                s += unit;
                assert_eq!(
                    difference_det_sign(&machine, r.axis, sign * s),
                    home,
                    "{:?} at {}",
                    r.axis,
                    sign * s
                );
            }
        }
    }
    // A search that ends before the crossing finds none.
    let search = AxisSearch::default();
    assert_eq!(
        singularity_crossing(&machine, Axis::Pitch, 1.0, 57f64.to_radians(), &search),
        None
    );
}
