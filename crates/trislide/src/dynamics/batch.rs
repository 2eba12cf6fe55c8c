//! Inverse dynamics of a sampled motion, sample by sample on all cores (rayon), with what
//! each sample exceeds: the rows `trislide dynamics` writes and `Machine.dynamics` returns.

use rayon::prelude::*;

use crate::dynamics::inverse::{InverseDynamics, inverse_dynamics_on_turntable};
use crate::dynamics::model::{ActuatorRatings, DynamicModel, Rating};
use crate::dynamics::motion::PoseSample;
use crate::dynamics::state::TurntableMotion;
use crate::geometry::Platform;
use crate::kinematics::inverse::inverse_kinematics;
use crate::machine::Turntable;

const ACTUATORS: [&str; 6] = ["slide1", "slide2", "slide3", "leg1", "leg2", "leg3"];
const JOINT_NAMES: [&str; 6] = ["d1", "d2", "d3", "l1", "l2", "l3"];

/// One sample's answer.
pub struct Row {
    /// Time, s.
    pub t: f64,
    /// The inverse dynamics, or why the sample could not be solved.
    pub result: Result<InverseDynamics, String>,
    /// With a turntable: its drive's torque, N·m (its own `I Ω̇` and the mechanism's), and
    /// its rate, rad/s.
    pub turntable: Option<(f64, f64)>,
    /// The `flags` column's entries: `unreachable:CODE`, `ACTUATOR_peak_force`,
    /// `JOINT_speed`, `JOINT_acceleration`, `turntable_torque`, `turntable_speed`,
    /// `turntable_acceleration`, `error: ...`.
    pub flags: Vec<String>,
}

fn rating_of(ratings: &ActuatorRatings, k: usize) -> &Rating {
    if k < 3 { &ratings.slide } else { &ratings.leg }
}

/// Solves every sample (on all cores) and flags what is over the ratings; with the
/// turntable's motion at each sample, on the turning base, its drive (`turntable`: inertia
/// and torque rating) giving the torque.
#[must_use]
pub fn solve_rows(
    platform: &Platform,
    model: &DynamicModel,
    ratings: &ActuatorRatings,
    samples: &[PoseSample],
    turntable: Option<(&[TurntableMotion], &Turntable)>,
) -> Vec<Row> {
    samples
        .par_iter()
        .enumerate()
        .map(|(index, s)| {
            let state = s.state();
            let spin = turntable.map(|(motion, drive)| (motion[index], drive));
            let mut flags = Vec::new();
            if let Ok(ik) = inverse_kinematics(platform, &s.pose) {
                for v in &ik.violations {
                    flags.push(format!("unreachable:{}", v.code()));
                }
            }
            let result = inverse_dynamics_on_turntable(
                platform,
                model,
                &state,
                &spin.map(|(m, _)| m).unwrap_or_default(),
            )
            .map_err(|e| e.to_string());
            let torque = match (&result, spin) {
                (Ok(id), Some((m, drive))) => {
                    let torque = drive.inertia * m.acceleration + id.turntable;
                    if torque.abs() > drive.max_torque {
                        flags.push("turntable_torque".to_owned());
                    }
                    // A rate or acceleration at its limit, to rounding, is within it.
                    let over = |v: f64, limit: f64| v.abs() > limit * (1.0 + 1e-9);
                    if over(m.rate, drive.limits[0]) {
                        flags.push("turntable_speed".to_owned());
                    }
                    if over(m.acceleration, drive.limits[1]) {
                        flags.push("turntable_acceleration".to_owned());
                    }
                    Some((torque, m.rate))
                }
                _ => None,
            };
            if let Ok(id) = &result {
                let (f, v, a) = (
                    id.efforts(),
                    id.rates.to_array(),
                    id.accelerations.to_array(),
                );
                for k in 0..6 {
                    let r = rating_of(ratings, k);
                    if f[k].abs() > r.peak_force {
                        flags.push(format!("{}_peak_force", ACTUATORS[k]));
                    }
                    if v[k].abs() > r.max_speed {
                        flags.push(format!("{}_speed", JOINT_NAMES[k]));
                    }
                    if a[k].abs() > r.max_acceleration {
                        flags.push(format!("{}_acceleration", JOINT_NAMES[k]));
                    }
                }
            } else if let Err(e) = &result {
                flags.push(format!("error: {e}"));
            }
            Row {
                t: s.t,
                result,
                turntable: torque,
                flags,
            }
        })
        .collect()
}
