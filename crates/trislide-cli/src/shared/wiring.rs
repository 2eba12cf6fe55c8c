//! `drive --test AXIS`: the wiring test. One actuator (`d1`..`l3`, or `all`, each in turn)
//! moves alone in a slow sine about home (0.2 Hz, up to ±10 mm; less where its travel ends or
//! another limit are nearer), the other five held at home, so that a rig builder sees which
//! motor turns and which way. The poses are computed before the loop (the forward kinematics
//! of each joint vector, one period a tick apart), so the loop only reads them.

use anyhow::{Result, anyhow, bail};
use trislide::drive::output::ACTUATORS;
use trislide::{JointVector, Platform, Pose, forward_kinematics, inverse_kinematics};

/// The sine's frequency, Hz.
pub const FREQUENCY_HZ: f64 = 0.2;
/// The largest amplitude, m.
pub const MAX_AMPLITUDE: f64 = 0.010;

/// One actuator's period of poses, a tick apart, and its amplitude (m).
#[derive(Debug, Clone)]
pub struct AxisTest {
    /// The actuator, 0 to 5.
    pub actuator: usize,
    /// The amplitude, m.
    pub amplitude: f64,
    /// The pose at each tick of one period.
    pub poses: Vec<Pose>,
}

/// The wiring test: each axis in turn, one period each.
#[derive(Debug, Clone)]
pub struct WiringTest {
    /// The axes, in the order they move.
    pub axes: Vec<AxisTest>,
    /// The joints at home, m.
    pub home: [f64; 6],
}

/// The poses of a period of actuator `k`'s sine with amplitude `a` (m), or why not (a pose
/// the FK does not reach, or one that breaks a limit).
fn period(
    platform: &Platform,
    home: [f64; 6],
    k: usize,
    a: f64,
    ticks: usize,
) -> Option<Vec<Pose>> {
    let mut poses = Vec::with_capacity(ticks);
    let mut guess = Pose::HOME;
    for n in 0..ticks {
        let phase = std::f64::consts::TAU * n as f64 / ticks as f64;
        let mut q = home;
        q[k] += a * phase.sin();
        let fk = forward_kinematics(platform, &JointVector::from_array(q), &guess).ok()?;
        let ik = inverse_kinematics(platform, &fk.pose).ok()?;
        if !ik.is_reachable() {
            return None;
        }
        let back = ik.joints.to_array();
        if back.iter().zip(q).any(|(b, q)| (b - q).abs() > 1e-7) {
            return None;
        }
        guess = fk.pose;
        poses.push(fk.pose);
    }
    Some(poses)
}

impl WiringTest {
    /// The test of `axis` (`d1`..`l3` or `all`, any case) at a tick period of `tick` s.
    ///
    /// # Errors
    /// For another name, or an actuator no amplitude of at least 0.5 mm moves alone.
    pub fn new(platform: &Platform, axis: &str, tick: f64) -> Result<Self> {
        let chosen: Vec<usize> = if axis.eq_ignore_ascii_case("all") {
            (0..6).collect()
        } else {
            vec![crate::shared::rig::actuator(axis).ok_or_else(|| {
                anyhow!(
                    "--test: '{axis}' is not one of {}, all",
                    ACTUATORS.join(", ")
                )
            })?]
        };
        let home = inverse_kinematics(platform, &Pose::HOME)
            .map_err(|e| anyhow!("--test: home: {e}"))?
            .joints
            .to_array();
        let [l_min, l_max] = platform.leg_length_range();
        let ticks = ((1.0 / FREQUENCY_HZ) / tick).round().max(8.0) as usize;
        let mut axes = Vec::new();
        for k in chosen {
            let (low, high) = if k < 3 {
                (0.0, platform.slideways()[k].length)
            } else {
                (l_min, l_max)
            };
            // 1 mm short of the travel ends, then halved until every pose is reachable.
            let mut a = MAX_AMPLITUDE
                .min(home[k] - low - 1e-3)
                .min(high - home[k] - 1e-3);
            let poses = loop {
                if a < 5e-4 {
                    bail!(
                        "--test {}: the actuator cannot move alone by 0.5 mm about home on this machine (a limit is at home)",
                        ACTUATORS[k]
                    );
                }
                if let Some(p) = period(platform, home, k, a, ticks) {
                    break p;
                }
                a *= 0.5;
            };
            axes.push(AxisTest {
                actuator: k,
                amplitude: a,
                poses,
            });
        }
        Ok(Self { axes, home })
    }

    /// The pose at tick `n`, and the actuator moving then.
    #[must_use]
    pub fn at(&self, n: usize) -> (Pose, usize) {
        let per = self.axes[0].poses.len();
        let axis = &self.axes[(n / per) % self.axes.len()];
        (axis.poses[n % per], axis.actuator)
    }

    /// What it does, in words.
    #[must_use]
    pub fn describe(&self) -> String {
        self.axes
            .iter()
            .map(|a| {
                format!(
                    "{} ±{:.1} mm about {:.1} mm",
                    ACTUATORS[a.actuator],
                    a.amplitude * 1e3,
                    self.home[a.actuator] * 1e3
                )
            })
            .collect::<Vec<_>>()
            .join(", then ")
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use trislide::joint_vector;

    /// Every pose of every axis' period moves its actuator alone: the others at home to a
    /// micrometre, the moving one on the sine.
    #[test]
    fn each_axis_moves_alone() {
        let m = Platform::paper_optimum();
        let test = WiringTest::new(&m, "ALL", 0.01).unwrap();
        assert_eq!(test.axes.len(), 6);
        for axis in &test.axes {
            assert!(axis.amplitude > 0.005, "{}", axis.amplitude);
            let span = axis.poses.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                let q = joint_vector(&m, p).unwrap().to_array();
                for k in 0..6 {
                    if k != axis.actuator {
                        assert!((q[k] - test.home[k]).abs() < 1e-6, "{k}: {q:?}");
                    }
                }
                let v = q[axis.actuator];
                (lo.min(v), hi.max(v))
            });
            assert!(
                (span.1 - span.0 - 2.0 * axis.amplitude).abs() < 1e-4,
                "{span:?}"
            );
        }
        assert!(WiringTest::new(&m, "x7", 0.01).is_err());
    }
}
