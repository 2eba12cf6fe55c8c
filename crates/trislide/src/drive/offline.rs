//! Motion cueing offline, as `trislide cue` and `Machine.cue` run it: a vehicle's motion
//! (the built-in scenarios, or samples) through the set-point generator one tick at a time
//! (the washout, or the predictive cueing, with the recorded future as its reference when
//! previewed), the samples interpolated at each tick ([`cue_run`]) or, for a recorded game
//! stream, each given to the tick it arrives at as the live loop gives its packets
//! ([`cue_arrivals`]), the turntable's torque, and [`judge`]: what the rider perceives of the
//! set-points against what the vehicle's driver perceives.
//!
//! [`judge`] works from the set-points alone: the head's position and attitude at each tick
//! (`[perception] head_mm` on the platform, the turntable's angle about the base's z axis),
//! their central differences (second-order one-sided ones at the ends) for the head's acceleration and angular velocity, the specific
//! force `Rᵀ (a + g ẑ)` and angular velocity in the head's frame, both through
//! [`crate::drive::perception::perceive`], and the vehicle's samples at the same times through
//! the same model.

use crate::drive::setpoint::{DriveOptions, Driver, Input, SetPoint};
use crate::dynamics::STANDARD_GRAVITY;
use crate::error::{Error, Result};
use crate::machine::Machine;

/// One vehicle sample: time (s), specific force (m/s², vehicle frame), angular velocity
/// (deg/s, vehicle frame).
pub type VehicleSample = (f64, [f64; 3], [f64; 3]);

/// The built-in scenarios' names.
pub const SCENARIOS: [&str; 5] = [
    "braking",
    "accelerating",
    "cornering",
    "sustained-turn",
    "drive",
];

/// A built-in vehicle scenario at 100 Hz: `braking` (a stop from 100 km/h at 0.8 g with a
/// 0.3 s onset), `accelerating` (0.3 g for 6 s), `cornering` (a 0.5 g left turn with its yaw
/// rate), `sustained-turn` (a 30°/s turn for 20 s: the disorientation profile; the canals
/// stop signalling it after some 10-20 s), or `drive` (all of them in a row).
///
/// # Errors
/// [`Error::InvalidInput`] (`what`: `scenario`) for an unknown name, naming the known ones.
pub fn scenario(name: &str) -> Result<Vec<VehicleSample>> {
    let g = STANDARD_GRAVITY;
    let ramp = |t: f64, start: f64, end: f64, rise: f64| -> f64 {
        let up = ((t - start) / rise).clamp(0.0, 1.0);
        let down = ((end - t) / rise).clamp(0.0, 1.0);
        let s = up.min(down);
        s * s * (3.0 - 2.0 * s)
    };
    type Profile = (f64, Box<dyn Fn(f64) -> VehicleSample>);
    let profile = |name: &str| -> Option<Profile> {
        Some(match name {
            "braking" => (
                8.0,
                Box::new(move |t| (t, [-0.8 * g * ramp(t, 1.0, 4.54, 0.3), 0.0, g], [0.0; 3])),
            ),
            "accelerating" => (
                9.0,
                Box::new(move |t| (t, [0.3 * g * ramp(t, 1.0, 7.0, 0.5), 0.0, g], [0.0; 3])),
            ),
            "cornering" => (10.0, {
                Box::new(move |t| {
                    let s = ramp(t, 1.0, 7.0, 1.0);
                    // 0.5 g at 25 m/s: yaw rate a/v.
                    (
                        t,
                        [0.0, 0.5 * g * s, g],
                        [0.0, 0.0, (0.5 * g / 25.0 * s).to_degrees()],
                    )
                })
            }),
            "sustained-turn" => (
                26.0,
                Box::new(move |t| (t, [0.0, 0.0, g], [0.0, 0.0, 30.0 * ramp(t, 1.0, 21.0, 1.0)])),
            ),
            _ => return None,
        })
    };
    let names: Vec<&str> = if name == "drive" {
        SCENARIOS[..4].to_vec()
    } else {
        vec![name]
    };
    let mut out = Vec::new();
    let mut offset = 0.0;
    for n in names {
        let (length, f) = profile(n).ok_or_else(|| Error::InvalidInput {
            what: "scenario".into(),
            reason: format!("'{n}' is not one of {}", SCENARIOS.join(", ")),
        })?;
        let count = (length * 100.0) as usize;
        for k in 0..count {
            let (t, fs, w) = f(k as f64 / 100.0);
            out.push((offset + t, fs, w));
        }
        offset += length;
    }
    Ok(out)
}

/// The vehicle sample at time `t`, linear between samples and held at the ends (zero with no
/// samples).
#[must_use]
pub fn vehicle_at(samples: &[VehicleSample], t: f64) -> ([f64; 3], [f64; 3]) {
    let k = samples.partition_point(|s| s.0 <= t);
    if k == 0 {
        return samples.first().map_or(([0.0; 3], [0.0; 3]), |s| (s.1, s.2));
    }
    if k >= samples.len() {
        let last = samples[samples.len() - 1];
        return (last.1, last.2);
    }
    let (a, b) = (samples[k - 1], samples[k]);
    let f = (t - a.0) / (b.0 - a.0);
    (
        std::array::from_fn(|i| a.1[i] + (b.1[i] - a.1[i]) * f),
        std::array::from_fn(|i| a.2[i] + (b.2[i] - a.2[i]) * f),
    )
}

/// The set-point generator's options for `machine` (its ratings, cueing and turntable) at a
/// tick rate (Hz), with the engage and park ramp (s), the watchdog (s), and yaw to a
/// turntable (implied by the machine's `[turntable]`).
///
/// # Errors
/// [`Error::InvalidInput`] for a tick rate (`what`: `rate`) that is not a positive number of
/// Hz up to 20 000.
pub fn drive_options(
    machine: &Machine,
    rate: f64,
    ramp: f64,
    watchdog: f64,
    turntable: bool,
) -> Result<DriveOptions> {
    if !(rate.is_finite() && rate > 0.0 && rate <= 20_000.0) {
        return Err(Error::InvalidInput {
            what: "rate".into(),
            reason: format!("must be a positive number of Hz up to 20000, got {rate}"),
        });
    }
    let mut o = DriveOptions::with_ratings(machine.ratings);
    o.period = 1.0 / rate;
    o.ramp = ramp;
    o.watchdog = watchdog;
    o.turntable = turntable || machine.turntable.is_some();
    if let Some(t) = machine.turntable {
        o.turntable_limits = t.limits;
        o.turntable_stop = t.park_acceleration;
    }
    o.cueing = machine.cueing;
    Ok(o)
}

/// The turntable's torque at each tick (N·m), when the description has `[turntable]` and
/// `[mass]`: the rate of change of the vertical angular momentum of the turntable
/// (`I Ω`) and of the whole mechanism on it
/// ([`crate::dynamics::vertical_angular_momentum`], the platform's twist from the
/// set-point's joint rates), by central differences over the ticks (one-sided at the ends).
fn turntable_torque(machine: &Machine, points: &[SetPoint], period: f64) -> Option<Vec<f64>> {
    let table = machine.turntable?;
    let model = machine.dynamics.as_ref()?;
    let platform = &machine.platform;
    let momentum: Vec<f64> = points
        .iter()
        .map(|p| {
            let twist = crate::kinematics::jacobian::forward_velocity(platform, &p.pose, &p.rates)
                .unwrap_or(crate::kinematics::jacobian::Twist {
                    linear: Default::default(),
                    angular: Default::default(),
                });
            let state = crate::dynamics::MotionState {
                twist,
                ..crate::dynamics::MotionState::at_rest(p.pose)
            };
            table.inertia * p.turntable[1]
                + crate::dynamics::vertical_angular_momentum(
                    platform,
                    &model.mass,
                    &state,
                    p.turntable[1],
                )
                .unwrap_or(0.0)
        })
        .collect();
    let n = momentum.len();
    if n < 2 {
        return Some(vec![0.0; n]);
    }
    Some(
        (0..n)
            .map(|k| {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                (momentum[b] - momentum[a]) / ((b - a) as f64 * period)
            })
            .collect(),
    )
}

/// The set-points of a vehicle's motion (`t_s`, specific force m/s², angular velocity
/// deg/s per sample, linear between samples), one per tick from the first sample's time to
/// the last (set-point times from 0), and the turntable's torque per tick (N·m) when the
/// description has `[turntable]` and `[mass]`.
///
/// # Errors
/// [`Error::InvalidInput`] for no samples, or options the set-point generator rejects.
pub fn cue_samples(
    machine: &Machine,
    samples: &[VehicleSample],
    options: &DriveOptions,
) -> Result<(Vec<SetPoint>, Option<Vec<f64>>)> {
    let run = cue_run(machine, samples, options, false)?;
    Ok((run.points, run.torque))
}

/// A cueing run offline: the set-points, the turntable's torque, and the predictive
/// cueing's statistics when it was selected.
#[derive(Debug, Clone)]
pub struct CueRun {
    /// One set-point per tick.
    pub points: Vec<SetPoint>,
    /// The turntable's torque per tick, N·m (see [`cue_samples`]).
    pub torque: Option<Vec<f64>>,
    /// The predictive cueing's solves.
    #[cfg(feature = "mpc")]
    pub mpc: Option<crate::drive::mpc::MpcStats>,
}

/// [`cue_samples`] with the predictive cueing's statistics, and with `preview` the recorded
/// future as the predictive cueing's reference over its horizon (no effect on the washout).
///
/// # Errors
/// As [`cue_samples`].
pub fn cue_run(
    machine: &Machine,
    samples: &[VehicleSample],
    options: &DriveOptions,
    preview: bool,
) -> Result<CueRun> {
    run(machine, samples, options, preview, Feed::Interpolated)
}

/// [`cue_run`] of samples as they arrived (a recorded game stream), fed as the live loop
/// feeds its packets: each sample to the first tick at or after its time and held until the
/// next, no input on the ticks between, so that a gap in the stream longer than the
/// watchdog ([`DriveOptions::watchdog`]) parks the machine as it would live (and the next
/// sample engages it again).
///
/// # Errors
/// As [`cue_samples`].
pub fn cue_arrivals(
    machine: &Machine,
    samples: &[VehicleSample],
    options: &DriveOptions,
    preview: bool,
) -> Result<CueRun> {
    run(machine, samples, options, preview, Feed::Arrivals)
}

/// How a run's samples reach the set-point generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Feed {
    /// Every tick, the samples interpolated linearly at its time.
    Interpolated,
    /// Each sample once, at the first tick at or after its time.
    Arrivals,
}

fn run(
    machine: &Machine,
    samples: &[VehicleSample],
    options: &DriveOptions,
    preview: bool,
    feed: Feed,
) -> Result<CueRun> {
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Err(Error::InvalidInput {
            what: "vehicle".into(),
            reason: "no vehicle samples".into(),
        });
    };
    let mut driver = Driver::new(&machine.platform, *options)?;
    let (start, end) = (first.0, last.0);
    #[cfg(feature = "mpc")]
    if preview {
        driver.set_preview(
            samples
                .iter()
                .map(|s| (s.0 - start, s.1, s.2.map(f64::to_radians)))
                .collect(),
        );
    }
    #[cfg(not(feature = "mpc"))]
    let _ = preview;
    let ticks = ((end - start) / options.period).floor() as usize + 1;
    let mut points = Vec::with_capacity(ticks);
    let mut next = 0;
    for k in 0..ticks {
        let t = start + k as f64 * options.period;
        let input = match feed {
            Feed::Interpolated => Some(vehicle_at(samples, t)),
            Feed::Arrivals => {
                // The newest sample that arrived since the last tick (at this tick's time,
                // to the rounding of the tick's time).
                let mut arrived = None;
                while next < samples.len() && samples[next].0 <= t + 1e-9 {
                    arrived = Some((samples[next].1, samples[next].2));
                    next += 1;
                }
                arrived
            }
        };
        points.push(driver.tick(
            t - start,
            input.map(|(f, w)| Input::Vehicle {
                specific_force: f,
                angular_velocity: w.map(f64::to_radians),
            }),
        ));
    }
    let torque = turntable_torque(machine, &points, options.period);
    Ok(CueRun {
        #[cfg(feature = "mpc")]
        mpc: driver.mpc_stats().cloned(),
        points,
        torque,
    })
}

/// One perceived channel's error over a run: RMS and peak of `|perceived − vehicle's|`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelError {
    /// Root mean square over the ticks.
    pub rms: f64,
    /// Largest magnitude.
    pub peak: f64,
}

/// What the rider perceived of a run's set-points against what the vehicle's driver
/// perceived ([`judge`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Judgement {
    /// Per channel fx, fy, fz (m/s²), wx, wy, wz (rad/s).
    pub channels: [ChannelError; 6],
    /// The specific force's error as a vector (its norm), m/s².
    pub specific_force: ChannelError,
    /// The angular velocity's error as a vector (its norm), rad/s.
    pub angular_velocity: ChannelError,
    /// Per actuator, the largest share of its travel from home to the end it moved towards
    /// (1: it reached the end).
    pub travel_used: [f64; 6],
    /// The set-points whose pose the exact IK finds unreachable.
    pub unreachable: usize,
    /// The rider's largest tilt (the platform's z axis from the vertical), rad.
    pub peak_tilt: f64,
}

/// Judges a run's set-points (a tick every `period` s, times from 0) against the vehicle
/// samples they were cued from (times from `samples[0].0`), with the vestibular model and
/// head of `perception`: see the module docs.
///
/// # Errors
/// [`Error::InvalidInput`] for fewer than four set-points, no samples, or invalid
/// perception parameters.
pub fn judge(
    machine: &Machine,
    perception: &crate::drive::perception::PerceptionParams,
    points: &[SetPoint],
    samples: &[VehicleSample],
    period: f64,
) -> Result<Judgement> {
    use crate::math::{Matrix3, Vector3};
    let n = points.len();
    let Some(first) = samples.first() else {
        return Err(Error::InvalidInput {
            what: "vehicle".into(),
            reason: "no vehicle samples".into(),
        });
    };
    if n < 4 {
        return Err(Error::InvalidInput {
            what: "set-points".into(),
            reason: format!("{n} set-points: at least four are needed"),
        });
    }
    let g = machine.cueing.gravity;
    let platform = &machine.platform;
    let height = platform.home_height();
    let frames: Vec<(Matrix3, Vector3)> = points
        .iter()
        .map(|p| {
            let spin = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), p.turntable[0])
                .into_inner();
            let r = spin * p.pose.rotation();
            let head = spin * (p.pose.origin(height) + p.pose.rotation() * perception.head);
            (r, head)
        })
        .collect();
    // Central differences inside, second-order one-sided ones at the ends.
    let felt: Vec<(f64, [f64; 3], [f64; 3])> = (0..n)
        .map(|k| {
            let x = |i: usize| frames[i].1;
            let r = |i: usize| frames[i].0;
            let (acc, dr) = if k == 0 {
                (
                    (2.0 * x(0) - 5.0 * x(1) + 4.0 * x(2) - x(3.min(n - 1))) / (period * period),
                    (-3.0 * r(0) + 4.0 * r(1) - r(2)) / (2.0 * period),
                )
            } else if k == n - 1 {
                let j = n - 1;
                (
                    (2.0 * x(j) - 5.0 * x(j - 1) + 4.0 * x(j - 2) - x(j.saturating_sub(3)))
                        / (period * period),
                    (3.0 * r(j) - 4.0 * r(j - 1) + r(j - 2)) / (2.0 * period),
                )
            } else {
                (
                    (x(k + 1) - 2.0 * x(k) + x(k - 1)) / (period * period),
                    (r(k + 1) - r(k - 1)) / (2.0 * period),
                )
            };
            let f = r(k).transpose() * (acc + g * Vector3::z());
            let w = r(k).transpose() * dr;
            let omega = [
                0.5 * (w[(2, 1)] - w[(1, 2)]),
                0.5 * (w[(0, 2)] - w[(2, 0)]),
                0.5 * (w[(1, 0)] - w[(0, 1)]),
            ];
            (points[k].t, [f.x, f.y, f.z], omega)
        })
        .collect();
    let wanted: Vec<(f64, [f64; 3], [f64; 3])> = points
        .iter()
        .map(|p| {
            let (f, w) = vehicle_at(samples, first.0 + p.t);
            (p.t, f, w.map(f64::to_radians))
        })
        .collect();
    let got = crate::drive::perception::perceive(perception, &felt, g)?;
    let want = crate::drive::perception::perceive(perception, &wanted, g)?;
    let mut channels = [ChannelError::default(); 6];
    let (mut force, mut angular) = (ChannelError::default(), ChannelError::default());
    for (p, v) in got.iter().zip(&want) {
        let e: [f64; 6] = std::array::from_fn(|c| {
            if c < 3 {
                p.specific_force[c] - v.specific_force[c]
            } else {
                p.angular_velocity[c - 3] - v.angular_velocity[c - 3]
            }
        });
        for c in 0..6 {
            channels[c].rms += e[c] * e[c];
            channels[c].peak = channels[c].peak.max(e[c].abs());
        }
        let (ef, ew) = (
            e[..3].iter().map(|x| x * x).sum::<f64>(),
            e[3..].iter().map(|x| x * x).sum::<f64>(),
        );
        force.rms += ef;
        force.peak = force.peak.max(ef.sqrt());
        angular.rms += ew;
        angular.peak = angular.peak.max(ew.sqrt());
    }
    let count = got.len() as f64;
    for c in channels.iter_mut().chain([&mut force, &mut angular]) {
        c.rms = (c.rms / count).sqrt();
    }
    // Travel: the readings' ranges (the geometric ones moved by the reading offsets).
    let ranges = platform.reading_ranges();
    let home = crate::kinematics::joint_vector(platform, &crate::pose::Pose::HOME)?.to_array();
    let mut travel_used = [0.0; 6];
    for k in 0..6 {
        let [lo, hi] = ranges[k];
        for p in points {
            let q = p.joints.to_array()[k];
            let share = if q >= home[k] {
                (q - home[k]) / (hi - home[k])
            } else {
                (home[k] - q) / (home[k] - lo)
            };
            travel_used[k] = f64::max(travel_used[k], share);
        }
    }
    let unreachable = points
        .iter()
        .filter(|p| !crate::kinematics::is_reachable(platform, &p.pose))
        .count();
    let peak_tilt = points
        .iter()
        .map(|p| {
            (p.pose.roll.cos() * p.pose.pitch.cos())
                .clamp(-1.0, 1.0)
                .acos()
        })
        .fold(0.0, f64::max);
    Ok(Judgement {
        channels,
        specific_force: force,
        angular_velocity: angular,
        travel_used,
        unreachable,
        peak_tilt,
    })
}
