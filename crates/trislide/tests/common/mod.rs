//! What the tests share: a mass model with every body and an off-centre platform, the
//! check of a real-time run's set-points against the machine's limits, and how smooth they
//! are.

#![allow(dead_code, clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3};
use trislide::drive::{DriveOptions, SetPoint};
use trislide::dynamics::{DynamicModel, Friction, MassProperties, STANDARD_GRAVITY};
use trislide::{Platform, is_reachable};

/// Every body with mass, the platform's centre of mass off its axis, a full inertia tensor.
pub fn mass() -> MassProperties {
    MassProperties {
        platform_mass: 150.0,
        platform_com: Vector3::new(0.012, -0.021, 0.05),
        platform_inertia: Matrix3::new(8.0, 0.3, -0.2, 0.3, 9.0, 0.1, -0.2, 0.1, 14.0),
        carriage_mass: 12.0,
        housing_mass: 6.0,
        housing_com: 0.15,
        housing_inertia: [0.01, 0.12],
        rod_mass: 3.0,
        rod_com: 0.2,
        rod_inertia: [0.002, 0.05],
        gravity: STANDARD_GRAVITY,
    }
}

pub fn model(mass: MassProperties) -> DynamicModel {
    DynamicModel {
        mass,
        friction: Friction::default(),
    }
}

/// Checks every set-point of a run: reachable, joints in range, speeds and accelerations
/// within the limits, speeds consistent with the positions.
pub fn check_set_points(
    machine: &Platform,
    o: &DriveOptions,
    points: &[SetPoint],
) -> Result<(), String> {
    let [l_min, l_max] = machine.leg_length_range();
    let mut previous: Option<&SetPoint> = None;
    for p in points {
        let q = p.joints.to_array();
        let v = p.rates.to_array();
        if !is_reachable(machine, &p.pose) {
            return Err(format!("t {}: unreachable {:?}", p.t, p.pose));
        }
        for k in 0..6 {
            let (lo, hi) = if k < 3 {
                (0.0, machine.slideways()[k].length)
            } else {
                (l_min, l_max)
            };
            if q[k] < lo - 1e-12 || q[k] > hi + 1e-12 {
                return Err(format!(
                    "t {}: joint {k} at {} outside [{lo}, {hi}]",
                    p.t, q[k]
                ));
            }
            let [v_max, a_max] = o.limits(k);
            if v[k].abs() > v_max * (1.0 + 1e-9) {
                return Err(format!("t {}: joint {k} speed {} > {v_max}", p.t, v[k]));
            }
            if let Some(prev) = previous {
                let a = (v[k] - prev.rates.to_array()[k]) / o.period;
                if a.abs() > a_max * (1.0 + 1e-6) {
                    return Err(format!("t {}: joint {k} acceleration {a} > {a_max}", p.t));
                }
                let moved = (q[k] - prev.joints.to_array()[k]) / o.period;
                if (moved - v[k]).abs() > 1e-6 * v_max {
                    return Err(format!(
                        "t {}: joint {k} moved at {moved}, reported {}",
                        p.t, v[k]
                    ));
                }
            }
        }
        // The command's pitch is clamped at 80°; the joints' path may pass it by a little, but
        // never comes near the Euler-angle singularity at 90°.
        if p.pose.pitch.abs() > 85f64.to_radians() {
            return Err(format!("t {}: pitch {}", p.t, p.pose.pitch));
        }
        previous = Some(p);
    }
    Ok(())
}

/// The largest joint acceleration (m/s²) and jerk (m/s³) of `points`, a tick of `period` s
/// apart, from second and third differences of the joint positions.
pub fn largest_joint_acceleration_and_jerk(points: &[SetPoint], period: f64) -> (f64, f64) {
    let q: Vec<[f64; 6]> = points.iter().map(|p| p.joints.to_array()).collect();
    let (mut acceleration, mut jerk) = (0.0f64, 0.0f64);
    for n in 2..q.len() {
        for k in 0..6 {
            let a = q[n][k] - 2.0 * q[n - 1][k] + q[n - 2][k];
            acceleration = acceleration.max(a.abs() / period.powi(2));
            if n >= 3 {
                let j = a - (q[n - 1][k] - 2.0 * q[n - 2][k] + q[n - 3][k]);
                jerk = jerk.max(j.abs() / period.powi(3));
            }
        }
    }
    (acceleration, jerk)
}
