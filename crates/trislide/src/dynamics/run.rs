//! A machine simulated under a controller, as `trislide simulate` and `Machine.simulate` run
//! it: the reference (an analytic motion or samples), the start, the step, and the tracking
//! error of every sample.

use crate::dynamics::inverse::inverse_dynamics_on_turntable;
use crate::dynamics::model::DynamicModel;
use crate::dynamics::motion::{Motion, PoseSample};
use crate::dynamics::simulation::{
    ComputedTorque, Controller, OpenLoop, Pd, SimulatedSample, State, TurntableProfile,
    simulate_on_turntable,
};
use crate::dynamics::state::{MotionState, TurntableMotion};
use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::inverse::{Placement, joint_vector};
use crate::machine::Machine;
use crate::pose::Pose;

/// The controllers a simulation runs under, by name.
pub const CONTROLLERS: [&str; 4] = ["feedforward", "pd", "computed-torque", "efforts"];

/// What a simulation runs: the controller and its gains, the start, the step and how long.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// One of [`CONTROLLERS`]: `feedforward`, `pd`, `computed-torque` or `efforts`.
    pub controller: String,
    /// PD stiffness, N/m.
    pub kp: f64,
    /// PD damping, N·s/m.
    pub kd: f64,
    /// Computed torque's natural frequency, Hz.
    pub bandwidth: f64,
    /// Start offset from the motion's first pose (mm, degrees), at rest.
    pub start_offset: Option<[f64; 6]>,
    /// RK4 step, s.
    pub step: f64,
    /// Duration, s (default: the trajectory's, the efforts table's, or 10 s).
    pub duration: Option<f64>,
}

/// The reference a simulation follows: an analytic motion, or samples interpolated linearly
/// (held at their ends).
pub struct Reference<'a> {
    /// The analytic motion, when there is one.
    pub motion: Option<&'a Motion>,
    /// The samples (empty when none is given).
    pub samples: &'a [PoseSample],
}

impl Reference<'_> {
    /// Whether a motion or samples were given (else the machine starts at rest at home).
    #[must_use]
    pub fn given(&self) -> bool {
        self.motion.is_some() || !self.samples.is_empty()
    }

    /// The reference state at time `t`, s.
    #[must_use]
    pub fn at(&self, t: f64) -> MotionState {
        if let Some(m) = self.motion {
            return m.sample(t).state();
        }
        let samples = self.samples;
        if samples.is_empty() {
            return MotionState::at_rest(Pose::HOME);
        }
        if samples.len() == 1 {
            return samples[0].state();
        }
        let k = samples
            .partition_point(|s| s.t <= t)
            .clamp(1, samples.len() - 1);
        let (a, b) = (&samples[k - 1], &samples[k]);
        let f = if b.t > a.t {
            ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let mix = |x: [f64; 6], y: [f64; 6]| -> [f64; 6] {
            std::array::from_fn(|i| x[i] + (y[i] - x[i]) * f)
        };
        MotionState::from_pose_derivatives(
            Pose::from_array(mix(a.pose.to_array(), b.pose.to_array())),
            &mix(a.rates, b.rates),
            &mix(a.accelerations, b.accelerations),
        )
    }
}

/// A simulation's answer: the samples, the duration simulated and, per sample, the largest
/// joint tracking error (m) when a reference was given.
pub struct Simulated {
    /// The simulated samples, one per step from t = 0.
    pub samples: Vec<SimulatedSample>,
    /// Simulated time, s.
    pub duration: f64,
    /// Largest joint error from the reference per sample, m (`None` without a reference).
    pub tracking: Vec<Option<f64>>,
}

/// The efforts table (`t` s, six efforts N per row) at `t`: linear between rows, held at the
/// ends.
#[must_use]
pub fn interpolate_efforts(table: &[(f64, [f64; 6])], t: f64) -> [f64; 6] {
    let k = table.partition_point(|(tk, _)| *tk <= t);
    if k == 0 {
        return table.first().map_or([0.0; 6], |r| r.1);
    }
    if k >= table.len() {
        return table[table.len() - 1].1;
    }
    let ((t0, a), (t1, b)) = (table[k - 1], table[k]);
    let f = (t - t0) / (t1 - t0);
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * f)
}

/// Simulates `machine` under `settings.controller` following `reference` (or under the
/// efforts table, `t_s` and six efforts, linear between rows).
///
/// # Errors
/// [`Error::InvalidDescription`] for a machine without `[mass]`; [`Error::InvalidInput`]
/// for an unknown controller, a step that is not a positive number of seconds up to 0.1,
/// a controller that needs a reference (`what`: `reference`) or an efforts table
/// (`efforts`) it lacks, or a simulation that stops (the state leaves the workspace).
pub fn simulate_machine(
    machine: &Machine,
    reference: &Reference<'_>,
    efforts: Option<&[(f64, [f64; 6])]>,
    settings: &Settings,
) -> Result<Simulated> {
    simulate_machine_on_turntable(machine, reference, efforts, settings, None)
}

fn invalid(what: &str, reason: impl Into<String>) -> Error {
    Error::InvalidInput {
        what: what.into(),
        reason: reason.into(),
    }
}

/// [`simulate_machine`] on a base turning as `turntable` says (prescribed): the dynamics, the
/// feed-forward and the computed torque all on the turning base.
///
/// # Errors
/// As [`simulate_machine`].
pub fn simulate_machine_on_turntable(
    machine: &Machine,
    reference: &Reference<'_>,
    efforts: Option<&[(f64, [f64; 6])]>,
    settings: &Settings,
    turntable: Option<&TurntableProfile<'_>>,
) -> Result<Simulated> {
    let still = |_: f64| TurntableMotion::default();
    let spin: &TurntableProfile<'_> = turntable.unwrap_or(&still);
    let simulate = |platform: &Platform,
                    model: &DynamicModel,
                    controller: &mut dyn Controller,
                    start: State,
                    duration: f64,
                    step: f64| {
        simulate_on_turntable(platform, model, controller, start, duration, step, spin)
    };
    let model = *machine.dynamics()?;
    let platform = &machine.platform;
    if !CONTROLLERS.contains(&settings.controller.as_str()) {
        return Err(invalid(
            "controller",
            format!(
                "'{}' is not one of {}",
                settings.controller,
                CONTROLLERS.join(", ")
            ),
        ));
    }
    let given = reference.given();
    if !given && settings.controller != "efforts" {
        return Err(invalid(
            "reference",
            "no motion to follow (the controller follows a reference)",
        ));
    }
    let duration = match (settings.duration, reference.samples.last()) {
        (Some(d), _) => d,
        (None, Some(last)) => last.t - reference.samples[0].t,
        (None, None) => 10.0,
    };
    let first = reference.at(0.0);
    let mut start = State {
        placement: Placement::from_pose(&first.pose, platform.home_height()),
        twist: first.twist,
    };
    if let Some(offset) = settings.start_offset {
        let o = Pose::from_mm_deg(offset);
        let p = first.pose.to_array();
        let shifted: [f64; 6] = std::array::from_fn(|k| p[k] + o.to_array()[k]);
        start = State::at_rest(platform, &Pose::from_array(shifted));
    }
    if !(settings.step.is_finite() && settings.step > 0.0 && settings.step <= 0.1) {
        return Err(invalid(
            "step",
            format!(
                "must be a positive number of seconds up to 0.1, got {}",
                settings.step
            ),
        ));
    }
    let simulated = match settings.controller.as_str() {
        "feedforward" => {
            let mut c = OpenLoop(|t: f64| {
                inverse_dynamics_on_turntable(platform, &model, &reference.at(t), &spin(t))
                    .map(|id| id.efforts())
                    .unwrap_or([f64::NAN; 6])
            });
            simulate(platform, &model, &mut c, start, duration, settings.step)
        }
        "efforts" => {
            let table = efforts.filter(|t| !t.is_empty()).ok_or_else(|| {
                invalid("efforts", "the controller 'efforts' needs an efforts table")
            })?;
            let duration = settings.duration.unwrap_or(table[table.len() - 1].0);
            if !given {
                start = State::at_rest(platform, &Pose::HOME);
            }
            let mut c = OpenLoop(|t: f64| interpolate_efforts(table, t));
            simulate(platform, &model, &mut c, start, duration, settings.step)
        }
        "pd" => {
            let mut c = Pd {
                platform,
                model: &model,
                kp: settings.kp,
                kd: settings.kd,
                reference: Box::new(|t| reference.at(t)),
            };
            simulate(platform, &model, &mut c, start, duration, settings.step)
        }
        _ => {
            let w = std::f64::consts::TAU * settings.bandwidth;
            let mut c = ComputedTorque {
                platform,
                model: &model,
                kp: w * w,
                kd: 2.0 * w,
                reference: Box::new(|t| reference.at(t)),
                turntable: Some(spin),
            };
            simulate(platform, &model, &mut c, start, duration, settings.step)
        }
    };
    let simulated = simulated.map_err(|e| invalid("simulation", format!("stopped: {e}")))?;
    let tracking = simulated
        .iter()
        .map(|s| {
            if !given {
                return None;
            }
            let want = joint_vector(platform, &reference.at(s.t).pose).ok()?;
            Some(
                (0..6)
                    .map(|k| (s.joints.to_array()[k] - want.to_array()[k]).abs())
                    .fold(0.0, f64::max),
            )
        })
        .collect();
    Ok(Simulated {
        samples: simulated,
        duration,
        tracking,
    })
}
