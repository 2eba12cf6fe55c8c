//! The safe set-point generator: cueing, workspace limiter, actuator speed and
//! acceleration limits, engage / park ramps and the input watchdog, one tick at a time.
//!
//! Each [`Driver::tick`]:
//! 1. takes the newest input, if any: vehicle motion (through the [`Washout`], or the
//!    predictive cueing of [`crate::drive::mpc`] when [`DriveOptions::mpc`] selects it), a direct pose,
//!    or a park / engage command; a non-finite input is ignored and flagged
//!    ([`status::INPUT_INVALID`]);
//! 2. runs the phase: parked at home → engaging (a quintic ramp from home to the cue over
//!    [`DriveOptions::ramp`]) → engaged → parking (from the command's pose, rate and
//!    acceleration back to home at rest over the same ramp: quintics that keep the
//!    acceleration continuous, so a park from motion is limited in jerk), parking on command,
//!    on a fault or when no valid input came for [`DriveOptions::watchdog`] seconds;
//! 3. limits the command: pitch to ±[`DriveOptions::pitch_limit`] (so no Euler-angle
//!    singularity at 90° reaches the output), then, when the pose is not reachable, back along
//!    its own direction from home (`λ · pose` with the largest reachable `λ ∈ [0, 1]`,
//!    by bisection: continuous, never a jump);
//!    A predictive plan's command and a profile's references move: the slew and the
//!    actuators then follow them with their own rate fed forward (braking only for the gap
//!    between them), within the same limits;
//! 4. moves each actuator towards the IK of that pose at most at its rated speed and
//!    acceleration, braking in time for its travel limits, so that every set-point keeps
//!    them whatever the input does (a training profile's references, [`Input::Motion`], and
//!    a predictive plan's command are followed at their own rates, in pose space, at the
//!    joints and, a profile's, on the turntable, and so exactly where they keep within the
//!    limits; a park's ramp is followed at its rate in pose space, and at the joints when what
//!    it took over was; the washout's cue and direct poses are braked for as targets at
//!    rest);
//! 5. moves the turntable: engaged, towards its reference within its speed and acceleration
//!    limits (a profile's at its own rate); otherwise to a stop at
//!    [`DriveOptions::turntable_stop`] (the gentle stop, or the machine's maximum after
//!    [`Driver::stop_turntable_at_maximum`]), its acceleration ramping over
//!    [`TURNTABLE_STOP_RAMP`] at either end, so that the stop is limited in jerk;
//! 6. reports the set-point (joint positions and speeds), its pose (FK, warm-started) and a
//!    status word of [`status`] bits.

// Index loops over the parallel per-axis arrays read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use crate::drive::cueing::{CueingParams, Washout, stopping_speed};
use crate::dynamics::ActuatorRatings;
use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::forward::forward_kinematics;
use crate::kinematics::{is_reachable, joint_vector};
use crate::math::Real;
use crate::pose::{JointVector, Pose};

/// Bits of the status word.
pub mod status {
    /// Engaged: following the input.
    pub const ENGAGED: u16 = 1 << 0;
    /// Ramping from home to the input.
    pub const ENGAGING: u16 = 1 << 1;
    /// Ramping back to home.
    pub const PARKING: u16 = 1 << 2;
    /// At rest at home.
    pub const PARKED: u16 = 1 << 3;
    /// A fault (forward kinematics failed): the machine holds and parks.
    pub const FAULT: u16 = 1 << 4;
    /// The workspace limiter scaled the command back.
    pub const WORKSPACE_LIMIT: u16 = 1 << 5;
    /// Some actuator is at its speed limit.
    pub const SPEED_LIMIT: u16 = 1 << 6;
    /// Some actuator is at its acceleration limit (or braking for its travel).
    pub const ACCELERATION_LIMIT: u16 = 1 << 7;
    /// Parking because no valid input came in time.
    pub const WATCHDOG: u16 = 1 << 8;
    /// This tick's input was not finite and was ignored.
    pub const INPUT_INVALID: u16 = 1 << 9;
    /// The command's pitch was clamped.
    pub const PITCH_LIMIT: u16 = 1 << 10;

    /// The names of the bits set in `word`, joined by `|` ("parked" when only that).
    #[must_use]
    pub fn describe(word: u16) -> String {
        const NAMES: [&str; 11] = [
            "engaged",
            "engaging",
            "parking",
            "parked",
            "fault",
            "workspace_limit",
            "speed_limit",
            "acceleration_limit",
            "watchdog",
            "input_invalid",
            "pitch_limit",
        ];
        NAMES
            .iter()
            .enumerate()
            .filter(|(k, _)| word & (1 << k) != 0)
            .map(|(_, n)| *n)
            .collect::<Vec<_>>()
            .join("|")
    }
}

/// Settings of a [`Driver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveOptions {
    /// Tick period, s (default 1 ms: 1 kHz).
    pub period: Real,
    /// Engage and park ramp duration, s (default 2).
    pub ramp: Real,
    /// Park when no valid input came for this long, s (default 0.1).
    pub watchdog: Real,
    /// Largest commanded |pitch|, rad (default 80°).
    pub pitch_limit: Real,
    /// Speed and acceleration limits per actuator kind: the `[actuators]` ratings; an
    /// unrated speed or acceleration takes [`DriveOptions::DEFAULT_RATINGS`].
    pub ratings: ActuatorRatings,
    /// The washout's parameters.
    pub cueing: CueingParams,
    /// Whether yaw goes to a turntable.
    pub turntable: bool,
    /// The turntable's `[speed, acceleration]` limits, rad/s and rad/s² (default 120°/s and
    /// 60°/s²).
    pub turntable_limits: [Real; 2],
    /// The deceleration of the turntable's stop when the machine parks, rad/s² (default
    /// 10°/s², a description's `[turntable] park_deg_s2`; at most `turntable_limits[1]`).
    pub turntable_stop: Real,
    /// The predictive cueing instead of the washout for vehicle motion (default `None`: the
    /// washout).
    pub mpc: Option<crate::drive::mpc::MpcOptions>,
}

/// The time over which the turntable's acceleration ramps from zero to the stop's
/// deceleration and back, s: the stop's jerk is at most its deceleration over this.
pub const TURNTABLE_STOP_RAMP: Real = 0.5;

impl DriveOptions {
    /// Speed and acceleration limits used where the ratings are silent: linear motors 1 m/s
    /// and 10 m/s², legs 0.5 m/s and 5 m/s².
    pub const DEFAULT_RATINGS: [[Real; 2]; 2] = [[1.0, 10.0], [0.5, 5.0]];

    /// Defaults with the given ratings.
    #[must_use]
    pub fn with_ratings(ratings: ActuatorRatings) -> Self {
        Self {
            period: 1e-3,
            ramp: 2.0,
            watchdog: 0.1,
            pitch_limit: 80f64.to_radians(),
            ratings,
            cueing: CueingParams::default(),
            turntable: false,
            turntable_limits: [120f64.to_radians(), 60f64.to_radians()],
            turntable_stop: 10f64.to_radians(),
            mpc: None,
        }
    }

    /// Per pose component, the `[speed, acceleration]` limits of the set-point generator's
    /// pose-space slew on `platform` (m/s, m/s², rad/s, rad/s²): a joint moves at most 1 per
    /// unit of translation and max |p_i| per radian (Euler rates move ω by at most as much
    /// again), so half the slowest actuator's limits, per unit of joint motion.
    #[must_use]
    pub fn slew_limits(&self, platform: &Platform) -> [[Real; 2]; 6] {
        let reach = platform
            .platform_joints()
            .iter()
            .map(|p| p.norm())
            .fold(0.0, Real::max)
            .max(1e-3);
        let slowest = (0..6).fold([Real::INFINITY; 2], |m, k| {
            let l = self.limits(k);
            [m[0].min(l[0]), m[1].min(l[1])]
        });
        std::array::from_fn(|k| {
            let per = if k < 3 { 0.5 } else { 0.5 / reach };
            [slowest[0] * per, slowest[1] * per]
        })
    }

    /// The predictive planner's configuration on `platform` under these options: the
    /// actuators' and the slew's limits, the turntable's, the rider's largest tilt and
    /// gravity of the washout's parameters, the `[mpc]` and `[perception]` of `mpc`.
    #[must_use]
    pub fn planner_config(
        &self,
        platform: &Platform,
        mpc: &crate::drive::mpc::MpcOptions,
    ) -> crate::drive::mpc::PlannerConfig {
        crate::drive::mpc::PlannerConfig {
            params: mpc.params,
            perception: mpc.perception,
            actuators: std::array::from_fn(|k| self.limits(k)),
            slew: self.slew_limits(platform),
            turntable: self.turntable.then_some(self.turntable_limits),
            tilt_max: self.cueing.tilt_max,
            gravity: self.cueing.gravity,
        }
    }

    /// `[speed, acceleration]` limits of actuator `k` (0..6), SI.
    #[must_use]
    pub fn limits(&self, k: usize) -> [Real; 2] {
        let (rating, default) = if k < 3 {
            (&self.ratings.slide, Self::DEFAULT_RATINGS[0])
        } else {
            (&self.ratings.leg, Self::DEFAULT_RATINGS[1])
        };
        let pick = |v: Real, d: Real| if v.is_finite() { v } else { d };
        [
            pick(rating.max_speed, default[0]),
            pick(rating.max_acceleration, default[1]),
        ]
    }
}

/// One input to a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    /// Vehicle motion at the driver's head: specific force (m/s², vehicle frame) and angular
    /// velocity (rad/s).
    Vehicle {
        /// Specific force `a - g`, m/s².
        specific_force: [Real; 3],
        /// Angular velocity, rad/s.
        angular_velocity: [Real; 3],
    },
    /// A platform pose to go to directly (home-relative).
    Pose(Pose),
    /// A platform pose (home-relative) and a turntable angle (rad, continuous) and rate
    /// (rad/s) to follow: a training profile's references.
    Motion {
        /// The pose.
        pose: Pose,
        /// The turntable's angle and rate.
        turntable: [Real; 2],
    },
    /// Ramp back to home and stay there.
    Park,
}

/// What a tick sends to the motor controllers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetPoint {
    /// Time, s.
    pub t: Real,
    /// Joint positions, m.
    pub joints: JointVector,
    /// Joint speeds, m/s.
    pub rates: JointVector,
    /// The pose of the joints (FK), home-relative.
    pub pose: Pose,
    /// Turntable angle (rad, continuous) and rate (rad/s).
    pub turntable: [Real; 2],
    /// [`status`] bits.
    pub status: u16,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Parked,
    Engaging {
        since: Real,
    },
    Engaged,
    /// From the slew's state at `since` (its pose components, rates and accelerations, SI)
    /// to home at rest, on [`parking_ramp`]; the joints fed the goals' rates when they were
    /// before (a plan's or a profile's), else chasing them as the washout's.
    Parking {
        since: Real,
        from: [[Real; 6]; 3],
        rate_time: Real,
        feed_joints: bool,
        watchdog: bool,
    },
}

/// The set-point generator; see the module docs.
#[derive(Debug)]
pub struct Driver<'a> {
    platform: &'a Platform,
    options: DriveOptions,
    washout: Washout,
    phase: Phase,
    latest: Option<Input>,
    last_valid: Real,
    command: Pose,
    joints: [Real; 6],
    rates: [Real; 6],
    pose: Pose,
    turntable: [Real; 2],
    /// The turntable's acceleration over the last tick, rad/s².
    turntable_acceleration: Real,
    /// Whether the turntable's stop runs at the machine's maximum.
    hard_stop: bool,
    range: [[Real; 2]; 6],
    home: [Real; 6],
    /// The slewed command's components and rates (SI).
    slew_pose: [Real; 6],
    slew_rate: [Real; 6],
    /// The slew's acceleration over the last tick (SI).
    slew_acceleration: [Real; 6],
    /// Per pose component, `[speed, acceleration]` limits of the slew.
    slew: [[Real; 2]; 6],
    /// The predictive cueing, when selected.
    #[cfg(feature = "mpc")]
    mpc: Option<crate::drive::mpc::MpcCueing>,
    /// The last tick's slew target (SI), while it is followed at its rate: a predictive
    /// plan's, a profile's references, a park's ramp.
    followed_target: Option<[Real; 6]>,
    /// The last tick's joint goals (SI), while they are followed at their rate: a plan's or a
    /// profile's, and a park's that took over from one.
    followed_goal: Option<[Real; 6]>,
}

/// The quintic `10τ³ - 15τ⁴ + 6τ⁵` on [0, 1].
fn smooth(tau: Real) -> Real {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// How long a park takes to bring the command's acceleration at its start to zero, s (at
/// most the ramp): short, so that an acceleration the park begins with moves the platform
/// little (at most `0.017 a₀ T_a²`: 2.7 mm from 2.5 m/s²), while its jerk stays about `9 a₀ / T_a`.
pub const PARK_ACCELERATION_RAMP: Real = 0.25;

/// The shortest time a park takes to bring the command's rate at its start to zero, s: a
/// park that begins moving along the workspace's boundary stops its rate this fast rather
/// than carry the platform outside.
pub const PARK_SHORTEST_RATE_RAMP: Real = 0.125;

/// The park's path from a moving command, per pose component: starting at `x0` with rate
/// `v0` and acceleration `a0` (`from`, SI) and ending at home (zero) at rest with no
/// acceleration `duration` s later, evaluated `tau` s in. The sum of three quintics: the
/// position's over `duration`, the rate's over `rate_time` (at most `duration`), the
/// acceleration's over [`PARK_ACCELERATION_RAMP`] or `rate_time` if shorter (each with zero
/// position, rate and acceleration at its end), so position, rate and acceleration are
/// continuous where the park takes over and its jerk is bounded (about `60 |x0| / T³ + 36
/// |v0| / T_v² + 9 |a0| / T_a` at most).
fn parking_ramp(from: &[[Real; 6]; 3], tau: Real, duration: Real, rate_time: Real) -> [Real; 6] {
    let s = (tau / duration).clamp(0.0, 1.0);
    let h0 = 1.0 - smooth(s);
    let u = (tau / rate_time).clamp(0.0, 1.0);
    let (u2, u3) = (u * u, u * u * u);
    let h1 = u - 6.0 * u3 + 8.0 * u2 * u2 - 3.0 * u3 * u2;
    let ta = PARK_ACCELERATION_RAMP.min(rate_time);
    let r = (tau / ta).clamp(0.0, 1.0);
    let h2 = 0.5 * r * r * (1.0 - r).powi(3);
    let [x0, v0, a0] = from;
    std::array::from_fn(|k| x0[k] * h0 + v0[k] * rate_time * h1 + a0[k] * ta * ta * h2)
}

fn scale_pose(pose: &Pose, s: Real) -> Pose {
    Pose::from_array(pose.to_array().map(|v| v * s))
}

impl<'a> Driver<'a> {
    /// A driver parked at home.
    ///
    /// # Errors
    /// For invalid options (period, ramp, watchdog, cueing parameters).
    pub fn new(platform: &'a Platform, options: DriveOptions) -> Result<Self> {
        for (what, v) in [
            ("period", options.period),
            ("ramp", options.ramp),
            ("watchdog", options.watchdog),
            ("pitch limit", options.pitch_limit),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidInput {
                    what: format!("drive {what}"),
                    reason: "must be a positive number".into(),
                });
            }
        }
        let washout = Washout::new(options.cueing, options.period, options.turntable)?;
        let home = joint_vector(platform, &Pose::HOME)?.to_array();
        let range = platform.reading_ranges();
        let slew = options.slew_limits(platform);
        #[cfg(feature = "mpc")]
        let mpc = match options.mpc {
            Some(m) => {
                let config = options.planner_config(platform, &m);
                Some(crate::drive::mpc::MpcCueing::new(
                    platform,
                    config,
                    options.cueing,
                    options.period,
                    m.solving,
                )?)
            }
            None => None,
        };
        #[cfg(not(feature = "mpc"))]
        if options.mpc.is_some() {
            return Err(Error::InvalidInput {
                what: "cueing".into(),
                reason: "the predictive cueing needs the library's `mpc` feature".into(),
            });
        }
        Ok(Self {
            #[cfg(feature = "mpc")]
            mpc,
            followed_target: None,
            followed_goal: None,
            platform,
            options,
            washout,
            phase: Phase::Parked,
            latest: None,
            last_valid: Real::NEG_INFINITY,
            command: Pose::HOME,
            joints: home,
            rates: [0.0; 6],
            pose: Pose::HOME,
            turntable: [0.0; 2],
            turntable_acceleration: 0.0,
            hard_stop: false,
            range,
            home,
            slew_pose: [0.0; 6],
            slew_rate: [0.0; 6],
            slew_acceleration: [0.0; 6],
            slew,
        })
    }

    /// The options.
    #[must_use]
    pub fn options(&self) -> &DriveOptions {
        &self.options
    }

    /// From now on, the turntable's stops run at its maximum acceleration
    /// (`turntable_limits[1]`, still ramping over [`TURNTABLE_STOP_RAMP`]) instead of
    /// [`DriveOptions::turntable_stop`]: the second abort's stop.
    pub fn stop_turntable_at_maximum(&mut self) {
        self.hard_stop = true;
    }

    /// The deceleration the turntable's stop runs at now, rad/s².
    #[must_use]
    pub fn turntable_stop(&self) -> Real {
        let a_max = self.options.turntable_limits[1];
        if self.hard_stop {
            a_max
        } else {
            self.options.turntable_stop.min(a_max)
        }
    }

    /// The turntable's next rate on its way to a stop from rate `v` and acceleration `a`
    /// (rad/s, rad/s²), with `b` the deceleration: from 0 towards the stop's `stop` at the jerk
    /// `j = stop / TURNTABLE_STOP_RAMP`, and down again on the curve `b = √(2 j u)` (`u` the
    /// speed left) that ends at rest with no deceleration left; an acceleration away from rest,
    /// or a deceleration above `stop`, goes towards `[0, stop]` at the machine's jerk
    /// (`turntable_limits[1] / TURNTABLE_STOP_RAMP`).
    fn stopping_rate(&self, v: Real, a: Real) -> Real {
        let t = self.options.period;
        let stop = self.turntable_stop();
        let jerk = stop / TURNTABLE_STOP_RAMP;
        let fast = self.options.turntable_limits[1].max(stop) / TURNTABLE_STOP_RAMP;
        if v == 0.0 {
            return 0.0;
        }
        let sign = v.signum();
        let (u, b) = (v.abs(), -a * sign);
        let toward = if b < 0.0 {
            (b + fast * t).min(stop)
        } else if b < stop {
            (b + jerk * t).min(stop)
        } else {
            (b - fast * t).max(stop)
        };
        // No more than the ramp down to rest allows, and no faster a fall than the machine's.
        // The `b` with `b = √(2 j u')` for the speed `u' = u - b t` left after this tick.
        let landing = (jerk * jerk * t * t + 2.0 * jerk * u).sqrt() - jerk * t;
        let next_b = toward.min(landing).max(b - fast * t);
        let next_u = u - next_b * t;
        if next_u <= 0.0 || (next_u < jerk * t * t && next_b <= jerk * t) {
            0.0
        } else {
            sign * next_u.min(self.options.turntable_limits[0])
        }
    }

    /// Park from the slew's state at time `since` (s): its pose, rate and acceleration are
    /// where [`parking_ramp`] starts, so a moving command is brought home without a jump in
    /// its rate or acceleration.
    fn start_parking(&mut self, since: Real, watchdog: bool) {
        // The slew's rate is its last tick's mean: at the tick's end it is half a tick's
        // acceleration on.
        let half = 0.5 * self.options.period;
        let rate = std::array::from_fn(|k| self.slew_rate[k] + self.slew_acceleration[k] * half);
        let from = [self.slew_pose, rate, self.slew_acceleration];
        // The rate taken to zero over the whole ramp, or faster where that would carry the
        // platform out of the workspace (checked along the path, once).
        let ramp = self.options.ramp;
        let inside = |rate_time: Real| {
            (1..=20)
                .map(|i| rate_time * Real::from(i) / 20.0)
                .chain((1..=20).map(|i| ramp * Real::from(i) / 20.0))
                .all(|tau| {
                    let pose = Pose::from_array(parking_ramp(&from, tau, ramp, rate_time));
                    is_reachable(self.platform, &pose)
                })
        };
        let mut rate_time = ramp;
        while rate_time > PARK_SHORTEST_RATE_RAMP && !inside(rate_time) {
            rate_time = (0.5 * rate_time).max(PARK_SHORTEST_RATE_RAMP);
        }
        self.phase = Phase::Parking {
            since,
            from,
            rate_time,
            feed_joints: self.followed_goal.is_some(),
            watchdog,
        };
        // The ramp starts where the slew is: its first step's rate is the ramp's own.
        self.followed_target = Some(self.slew_pose);
    }

    /// The predictive cueing's statistics, when it is selected.
    #[cfg(feature = "mpc")]
    #[must_use]
    pub fn mpc_stats(&self) -> Option<&crate::drive::mpc::MpcStats> {
        self.mpc.as_ref().map(|m| m.stats())
    }

    /// With the predictive cueing: the recorded future of the vehicle's motion (`(t, specific
    /// force m/s², angular velocity rad/s)` on this driver's clock) as its reference over the
    /// horizon. Without it, nothing.
    #[cfg(feature = "mpc")]
    pub fn set_preview(&mut self, samples: Vec<crate::drive::mpc::Sample>) {
        if let Some(m) = &mut self.mpc {
            m.set_preview(samples);
        }
    }

    /// The largest `λ ∈ [0, 1]` with `λ · pose` reachable (home is), by bisection to 1e-9.
    fn limit_to_workspace(&self, pose: &Pose) -> (Pose, bool) {
        if is_reachable(self.platform, pose) {
            return (*pose, false);
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if is_reachable(self.platform, &scale_pose(pose, mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (scale_pose(pose, lo), true)
    }

    /// One tick at time `now` (s) with the newest input received since the last tick.
    pub fn tick(&mut self, now: Real, input: Option<Input>) -> SetPoint {
        let mut word = 0u16;
        if let Some(i) = input {
            let finite = match i {
                Input::Vehicle {
                    specific_force,
                    angular_velocity,
                } => specific_force
                    .iter()
                    .chain(&angular_velocity)
                    .all(|v| v.is_finite()),
                Input::Pose(p) => p.to_array().iter().all(|v| v.is_finite()),
                Input::Motion { pose, turntable } => pose
                    .to_array()
                    .iter()
                    .chain(&turntable)
                    .all(|v| v.is_finite()),
                Input::Park => true,
            };
            if finite {
                self.last_valid = now;
                if matches!(i, Input::Park) {
                    if !matches!(self.phase, Phase::Parked | Phase::Parking { .. }) {
                        self.start_parking(now - self.options.period, false);
                    }
                } else {
                    self.latest = Some(i);
                    if self.phase == Phase::Parked {
                        self.washout.reset();
                        #[cfg(feature = "mpc")]
                        if let Some(m) = &mut self.mpc {
                            m.reset(now);
                        }
                        self.phase = Phase::Engaging { since: now };
                    }
                }
            } else {
                word |= status::INPUT_INVALID;
            }
        }
        if matches!(self.phase, Phase::Engaging { .. } | Phase::Engaged)
            && now - self.last_valid > self.options.watchdog
        {
            self.start_parking(now - self.options.period, true);
        }
        // The cue of the held input.
        let mut cue_turntable = self.turntable;
        #[cfg_attr(not(feature = "mpc"), allow(unused_mut))]
        let mut planned = false;
        let cue = match self.latest {
            Some(Input::Vehicle {
                specific_force,
                angular_velocity,
            }) if !matches!(self.phase, Phase::Parked | Phase::Parking { .. }) => {
                #[cfg(feature = "mpc")]
                let c = match &mut self.mpc {
                    Some(m) => {
                        let c = m.step(now, specific_force, angular_velocity);
                        planned = !m.fallen_back();
                        c
                    }
                    None => self.washout.step(specific_force, angular_velocity),
                };
                #[cfg(not(feature = "mpc"))]
                let c = self.washout.step(specific_force, angular_velocity);
                cue_turntable = c.turntable;
                c.pose
            }
            Some(Input::Pose(p)) => p,
            Some(Input::Motion { pose, turntable }) => {
                if self.options.turntable {
                    cue_turntable = turntable;
                }
                pose
            }
            _ => Pose::HOME,
        };
        let target = match self.phase {
            Phase::Parked => {
                word |= status::PARKED;
                Pose::HOME
            }
            Phase::Engaging { since } => {
                let s = smooth((now - since) / self.options.ramp);
                if s >= 1.0 {
                    self.phase = Phase::Engaged;
                    word |= status::ENGAGED;
                } else {
                    word |= status::ENGAGING;
                }
                scale_pose(&cue, s)
            }
            Phase::Engaged => {
                word |= status::ENGAGED;
                cue
            }
            Phase::Parking {
                since,
                from,
                rate_time,
                watchdog,
                ..
            } => {
                if watchdog {
                    word |= status::WATCHDOG;
                }
                let tau = now - since;
                if tau >= self.options.ramp
                    && self.rates.iter().all(|v| *v == 0.0)
                    && self.joints == self.home
                {
                    self.phase = Phase::Parked;
                    self.latest = None;
                    word |= status::PARKED;
                } else {
                    word |= status::PARKING;
                }
                Pose::from_array(parking_ramp(&from, tau, self.options.ramp, rate_time))
            }
        };
        // The turntable turns only while engaged, and stops smoothly otherwise.
        let turntable_target = if matches!(self.phase, Phase::Engaged | Phase::Engaging { .. }) {
            cue_turntable
        } else {
            [self.turntable[0], 0.0]
        };
        // Limits: pitch, then the workspace along the command's own direction.
        // Angles to (-π, π] first: a command of 50 000 rad of roll is an orientation, not a
        // direction to scale along.
        let wrap = |a: Real| {
            let w =
                (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            if w.is_finite() { w } else { 0.0 }
        };
        let mut limited = target;
        limited.roll = wrap(limited.roll);
        limited.pitch = wrap(limited.pitch);
        limited.yaw = wrap(limited.yaw);
        let pitch_limit = self.options.pitch_limit;
        if limited.pitch.abs() > pitch_limit {
            limited.pitch = limited.pitch.clamp(-pitch_limit, pitch_limit);
            word |= status::PITCH_LIMIT;
        }
        // Slew the command in pose space: each component towards its target at most at
        // `slew` speed and acceleration (half the slowest actuator's, per unit of joint motion
        // a component causes), braking to arrive without overshoot. The joints then follow the
        // command exactly almost always, so the set-point's pose is the command, on the
        // straight path between the command's targets.
        //
        // A profile's references (`Input::Motion`, smooth by construction) are followed at
        // their own rates, what is left over braked for: so they are followed exactly where
        // they keep within the limits. Other inputs are braked for as targets at rest.
        let t = self.options.period;
        let follow = matches!(self.latest, Some(Input::Motion { .. }))
            && matches!(self.phase, Phase::Engaged | Phase::Engaging { .. });
        // The washout's cue is not followed at its rate: its rates step at every packet of a
        // game's telemetry (the rotational channel's high-pass passes a step of the angular
        // velocity straight to the angle's rate), which the slew would reproduce at its
        // acceleration limit; braked for as a target at rest, it is smoothed instead.
        let target_array = limited.to_array();
        let following = planned || follow;
        // What is fed forward: the slew's target and the joints' goals while following; a
        // park's ramp in pose space, and at the joints when it took over from a followed
        // command.
        let (target_fed, goals_fed) = match self.phase {
            Phase::Parking { feed_joints, .. } => (true, feed_joints),
            _ => (following, following),
        };
        let previous_target = if target_fed {
            self.followed_target
        } else {
            None
        };
        let previous_goal = if goals_fed { self.followed_goal } else { None };
        let mut slewed = self.slew_pose;
        for k in 0..6 {
            let [v_max, a_max] = self.slew[k];
            let (x, v) = (self.slew_pose[k], self.slew_rate[k]);
            let to_go = target_array[k] - x;
            let stop = |d: Real| stopping_speed(d, a_max, t);
            // A plan's or a profile's target moves: its own rate fed forward, braking for the
            // gap only.
            let ahead = previous_target.map_or(0.0, |last| (target_array[k] - last[k]) / t);
            let gap = to_go - ahead * t;
            let wanted = (ahead + (gap / t).clamp(-stop(-gap), stop(gap))).clamp(-v_max, v_max);
            let next = wanted.clamp(v - a_max * t, v + a_max * t);
            self.slew_acceleration[k] = (next - v) / t;
            self.slew_rate[k] = next;
            slewed[k] = x + next * t;
            if (slewed[k] - target_array[k]).abs() < 1e-12 && next.abs() <= a_max * t {
                slewed[k] = target_array[k];
            }
        }
        self.slew_pose = slewed;
        let (limited, scaled) = self.limit_to_workspace(&Pose::from_array(slewed));
        if scaled {
            word |= status::WORKSPACE_LIMIT;
        }
        self.command = limited;
        let goal = joint_vector(self.platform, &limited)
            .map(|q| q.to_array())
            .unwrap_or(self.joints);
        // Each actuator towards its goal within its speed and acceleration, braking in time.
        let mut joints = self.joints;
        let mut rates = self.rates;
        for k in 0..6 {
            let [v_max, a_max] = self.options.limits(k);
            let q = self.joints[k];
            let v = self.rates[k];
            // Arrive without overshoot: the speed from which braking at a_max stops at the goal
            // (following a plan or a profile: at the goal's own rate, what is left over braked
            // for).
            let to_goal = goal[k] - q;
            let stop = |d: Real| stopping_speed(d, a_max, t);
            let ahead = previous_goal.map_or(0.0, |last| (goal[k] - last[k]) / t);
            let gap = to_goal - ahead * t;
            let mut wanted = ahead + (gap / t).clamp(-stop(-gap), stop(gap));
            if wanted.abs() > v_max {
                wanted = wanted.clamp(-v_max, v_max);
                word |= status::SPEED_LIMIT;
            }
            // Travel limits: brake in time for them.
            let [lo, hi] = self.range[k];
            wanted = wanted.clamp(-stop(q - lo), stop(hi - q));
            let next = wanted.clamp(v - a_max * t, v + a_max * t);
            if (next - wanted).abs() > 1e-12 {
                word |= status::ACCELERATION_LIMIT;
            }
            let moved = (q + next * t).clamp(lo, hi);
            rates[k] = (moved - q) / t;
            joints[k] = moved;
        }
        // Snap to the goal when it is reached (no creeping forever at rounding level).
        for k in 0..6 {
            if (joints[k] - goal[k]).abs() < 1e-12
                && rates[k].abs() <= self.options.limits(k)[1] * t
            {
                joints[k] = goal[k];
            }
        }
        self.joints = joints;
        self.rates = rates;
        self.followed_target = target_fed.then_some(target_array);
        self.followed_goal = goals_fed.then_some(goal);
        let q = JointVector::from_array(joints);
        // The set-point's pose: the command itself when the joints have reached it; else FK
        // continued from the previous pose, or from the command should that jump (the joints
        // moved at most v_max·T, so the pose cannot move far in one tick).
        let on_goal = (0..6).all(|k| (joints[k] - goal[k]).abs() <= 1e-12);
        let solved = if on_goal {
            Ok(limited)
        } else {
            let near = |p: &Pose| {
                let (a, b) = (p.to_array(), self.pose.to_array());
                (0..6).all(|k| (a[k] - b[k]).abs() < 0.02)
            };
            forward_kinematics(self.platform, &q, &self.pose)
                .map(|fk| fk.pose)
                .ok()
                .filter(near)
                .or_else(|| {
                    forward_kinematics(self.platform, &q, &limited)
                        .map(|fk| fk.pose)
                        .ok()
                })
                .ok_or(())
        };
        match solved {
            Ok(pose) => self.pose = pose,
            Err(()) => {
                word |= status::FAULT;
                if !matches!(self.phase, Phase::Parking { .. } | Phase::Parked) {
                    self.start_parking(now, false);
                }
            }
        }
        // Turntable: towards its target angle (engaged) or to a stop (otherwise) within its
        // speed and acceleration limits, braking to arrive; unlimited in travel.
        let [v_max, a_max] = self.options.turntable_limits;
        let v = self.turntable[1];
        let rate = if matches!(self.phase, Phase::Engaged | Phase::Engaging { .. }) {
            // Following a profile: at the target's own rate, what is left over braked for (a
            // target moving consistently with its rate is followed exactly); otherwise braked
            // for as a target at rest.
            let along = if follow { turntable_target[1] } else { 0.0 };
            let left = turntable_target[0] - self.turntable[0] - along * t;
            let stop = |d: Real| stopping_speed(d, a_max, t);
            (along + (left / t).clamp(-stop(-left), stop(left)))
                .clamp(-v_max, v_max)
                .clamp(v - a_max * t, v + a_max * t)
        } else {
            self.stopping_rate(v, self.turntable_acceleration)
        };
        self.turntable_acceleration = (rate - v) / t;
        self.turntable = [self.turntable[0] + rate * t, rate];
        SetPoint {
            t: now,
            joints: q,
            rates: JointVector::from_array(rates),
            pose: self.pose,
            turntable: self.turntable,
            status: word,
        }
    }
}
