//! Motion cueing: the classical washout filter (Reid and Nahon), from the vehicle's
//! specific force and angular velocity at the driver's head to a platform pose.
//!
//! Frames: the vehicle frame has x forward, y left, z up (ISO 8855), and maps onto the
//! platform's pose axes one to one (surge x, sway y, heave z; roll about x, pitch about y, yaw
//! about z). The specific force is `f = a - g` in the vehicle frame: a vehicle at rest on level
//! ground reads `f = (0, 0, +9.81)` m/s².
//!
//! Channels, for each axis (every gain, break frequency, damping and limit is a field of
//! [`CueingParams`], a key of the description's `[cueing]` table):
//! - **translational**: `a = clamp(k_t f, ±a_max)` (with `g` taken off `f_z` first), through the
//!   second-order high-pass `s² / (s² + 2 ζ_t ω_t s + ω_t²)` and the first-order return term
//!   `s / (s + ω_b)`, then integrated twice: position `x = a · s / ((s² + 2 ζ_t ω_t s + ω_t²)
//!   (s + ω_b))`;
//! - **tilt coordination**: the sustained part of the specific force, through the second-order
//!   low-pass `ω_l² / (s² + 2 ζ_l ω_l s + ω_l²)` of `k_t f_x, k_t f_y`, becomes the tilt that
//!   lets gravity stand in for it, `pitch = -atan(f_x / g)`, `roll = atan(f_y / g)` (so that
//!   the tilted platform feels `R^T (0, 0, g)` with the same horizontal component), limited to
//!   `tilt_max` and rate-limited to `tilt_rate_max` (kept below the rotation perception
//!   threshold, so that the tilt itself is not felt as a rotation), its rate changing by at
//!   most `tilt_acceleration_max` (braking to arrive at the target at rest, so that starting
//!   and ending a tilt is no jolt), and added to roll and pitch;
//! - **rotational**: `ω = clamp(k_r ω_vehicle, ±ω_max)` through the second-order high-pass
//!   `s² / (s² + 2 ζ_r ω_r s + ω_r²)` and integrated: angle `= ω · s / (s² + 2 ζ_r ω_r s +
//!   ω_r²)`.
//!
//! Each filter is a continuous state-space system discretised exactly for a held input (zero
//! order hold, `exp(A T)`) at the tick period `T`, so its frequency response is the transfer
//! function's up to the hold's half-sample delay.
//!
//! With a **yaw turntable** (the paper's 360° trainer), yaw does not go through the washout:
//! the turntable follows the vehicle's own heading one to one (`∫ ω_z`, continuous,
//! unbounded) and the platform's yaw channel is left at zero.

// Index loops over the parallel per-axis arrays read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use crate::error::{Error, Result};
use crate::math::Real;
use crate::pose::Pose;

/// Every parameter of the washout (SI: rad/s, m/s², rad). Defaults: the classical
/// algorithm's structure (Reid and Nahon, "Flight simulation motion-base drive algorithms",
/// UTIAS Report 296, 1985), critically damped, with the scales and break frequencies chosen
/// for this kind of machine's small travel (the default machine's ±155 mm surge and ±135 mm
/// sway): a 0.8 g stop at scale 0.4 and ω_t = 5 rad/s peaks near 100 mm. The tilt rate
/// limit of 3°/s is the roll/pitch rate commonly taken as the perception threshold. They are
/// a starting point: tune them to the rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CueingParams {
    /// Scale of the specific force, per axis x, y, z (`[cueing] translational_scale`).
    pub translational_scale: [Real; 3],
    /// Limit of the scaled specific force, m/s² (`translational_limit_mps2`).
    pub translational_limit: Real,
    /// High-pass break frequency ω_t, rad/s (`translational_break_rad_s`).
    pub translational_break: Real,
    /// High-pass damping ζ_t (`translational_damping`).
    pub translational_damping: Real,
    /// Return-term break frequency ω_b, rad/s (`return_break_rad_s`).
    pub return_break: Real,
    /// Tilt-coordination low-pass break frequency ω_l, rad/s (`tilt_break_rad_s`).
    pub tilt_break: Real,
    /// Tilt-coordination low-pass damping ζ_l (`tilt_damping`).
    pub tilt_damping: Real,
    /// Largest tilt, rad (`tilt_max_deg`).
    pub tilt_max: Real,
    /// Largest tilt rate, rad/s (`tilt_rate_max_deg_s`).
    pub tilt_rate_max: Real,
    /// Largest tilt acceleration, rad/s² (`tilt_acceleration_max_deg_s2`, default 20°/s²: the
    /// 3°/s reached in 0.15 s). Without it a tilt would start and stop within a tick, a jolt
    /// at the legs (on the default machine 6.9 m/s² for a few milliseconds).
    pub tilt_acceleration_max: Real,
    /// Scale of the angular velocity, per axis roll, pitch, yaw (`rotational_scale`).
    pub rotational_scale: [Real; 3],
    /// Limit of the scaled angular velocity, rad/s (`rotational_limit_deg_s`).
    pub rotational_limit: Real,
    /// Rotational high-pass break frequency ω_r, rad/s (`rotational_break_rad_s`).
    pub rotational_break: Real,
    /// Rotational high-pass damping ζ_r (`rotational_damping`).
    pub rotational_damping: Real,
    /// Gravitational acceleration, m/s² (`gravity_mps2`).
    pub gravity: Real,
}

impl Default for CueingParams {
    fn default() -> Self {
        Self {
            translational_scale: [0.4, 0.4, 0.4],
            translational_limit: 10.0,
            translational_break: 5.0,
            translational_damping: 1.0,
            return_break: 0.5,
            tilt_break: 5.0,
            tilt_damping: 1.0,
            tilt_max: 15f64.to_radians(),
            tilt_rate_max: 3f64.to_radians(),
            tilt_acceleration_max: 20f64.to_radians(),
            rotational_scale: [0.5, 0.5, 0.5],
            rotational_limit: 60f64.to_radians(),
            rotational_break: 1.0,
            rotational_damping: 1.0,
            gravity: crate::dynamics::STANDARD_GRAVITY,
        }
    }
}

impl CueingParams {
    /// Checks every value: finite, scales not negative, break frequencies, damping, limits
    /// and gravity positive.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the `cueing.` key.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, reason: &str| Error::InvalidInput {
            what: format!("cueing.{key}"),
            reason: reason.to_owned(),
        };
        for (key, values) in [
            ("translational_scale", self.translational_scale),
            ("rotational_scale", self.rotational_scale),
        ] {
            if values.iter().any(|v| !v.is_finite() || *v < 0.0) {
                return Err(bad(key, "must be finite numbers, zero or more"));
            }
        }
        for (key, v) in [
            ("translational_limit_mps2", self.translational_limit),
            ("translational_break_rad_s", self.translational_break),
            ("translational_damping", self.translational_damping),
            ("return_break_rad_s", self.return_break),
            ("tilt_break_rad_s", self.tilt_break),
            ("tilt_damping", self.tilt_damping),
            ("tilt_max_deg", self.tilt_max),
            ("tilt_rate_max_deg_s", self.tilt_rate_max),
            ("tilt_acceleration_max_deg_s2", self.tilt_acceleration_max),
            ("rotational_limit_deg_s", self.rotational_limit),
            ("rotational_break_rad_s", self.rotational_break),
            ("rotational_damping", self.rotational_damping),
            ("gravity_mps2", self.gravity),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(key, "must be a positive finite number"));
            }
        }
        if self.tilt_max >= std::f64::consts::FRAC_PI_2 {
            return Err(bad("tilt_max_deg", "must be below 90°"));
        }
        Ok(())
    }
}

/// The largest speed (m/s, or rad/s) from which braking at `a_max` by `a_max·period` a tick
/// stops within `distance`: moving at v now and braking after covers at most `v²/(2a) + vT/2 +
/// aT²/8`; within `a_max·T²` one step lands on the mark and the next stops.
pub(crate) fn stopping_speed(distance: Real, a_max: Real, period: Real) -> Real {
    let t = period;
    let room = (distance - a_max * t * t / 8.0).max(0.0);
    let braking = a_max * ((t * t / 4.0 + 2.0 * room / a_max).sqrt() - t / 2.0);
    braking.max((distance.max(0.0) / t).min(a_max * t))
}

/// A single-input linear filter of order at most 3, discretised by zero-order hold: state
/// `x ← A_d x + B_d u`, outputs linear in the state and the input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filter {
    order: usize,
    ad: [[Real; 3]; 3],
    bd: [Real; 3],
    state: [Real; 3],
    /// The continuous system, for outputs that need the input: `ẋ = A x + B u`.
    a: [[Real; 3]; 3],
    b: [Real; 3],
}

impl Filter {
    /// The controllable canonical form of `1 / (s^n + c_(n-1) s^(n-1) + .. + c_0)` (states
    /// `z, ż, z̈`), discretised at period `t` (s). `denominator` lists `c_0 .. c_(n-1)`.
    #[must_use]
    pub fn canonical(denominator: &[Real], t: Real) -> Self {
        let n = denominator.len();
        let mut a = [[0.0; 3]; 3];
        let mut b = [0.0; 3];
        for i in 0..n.saturating_sub(1) {
            a[i][i + 1] = 1.0;
        }
        for (j, c) in denominator.iter().enumerate() {
            a[n - 1][j] = -c;
        }
        b[n - 1] = 1.0;
        // exp([[A, B], [0, 0]] t) = [[A_d, B_d], [0, 1]].
        let m = nalgebra::DMatrix::from_fn(n + 1, n + 1, |r, c| {
            if r < n && c < n {
                a[r][c] * t
            } else if r < n && c == n {
                b[r] * t
            } else {
                0.0
            }
        })
        .exp();
        let mut ad = [[0.0; 3]; 3];
        let mut bd = [0.0; 3];
        for r in 0..n {
            for c in 0..n {
                ad[r][c] = m[(r, c)];
            }
            bd[r] = m[(r, n)];
        }
        Self {
            order: n,
            ad,
            bd,
            state: [0.0; 3],
            a,
            b,
        }
    }

    /// Advances one period with input `u` held over it.
    pub fn step(&mut self, u: Real) {
        let n = self.order;
        let mut next = [0.0; 3];
        for r in 0..n {
            let mut v = self.bd[r] * u;
            for c in 0..n {
                v += self.ad[r][c] * self.state[c];
            }
            next[r] = v;
        }
        self.state = next;
    }

    /// State component `k` (`z`, `ż`, `z̈` for k = 0, 1, 2).
    #[must_use]
    pub fn state(&self, k: usize) -> Real {
        self.state[k]
    }

    /// The derivative of the highest state, `z^(n)` = `A x + B u` (last row), at input `u`.
    #[must_use]
    pub fn highest_derivative(&self, u: Real) -> Real {
        let n = self.order;
        let mut v = self.b[n - 1] * u;
        for c in 0..n {
            v += self.a[n - 1][c] * self.state[c];
        }
        v
    }

    /// Sets the state to zero.
    pub fn reset(&mut self) {
        self.state = [0.0; 3];
    }
}

/// The washout's output at one tick: the platform pose (home-relative) and its component
/// rates, and the turntable angle and rate when there is one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cue {
    /// The platform pose.
    pub pose: Pose,
    /// Rates of its six components, m/s and rad/s.
    pub rates: [Real; 6],
    /// Turntable angle (rad, continuous) and rate (rad/s); zeros without a turntable.
    pub turntable: [Real; 2],
}

/// The vehicle's motion, or rest (`f = (0, 0, g)`, `ω = 0`, SI) when any of it is not
/// finite: what the cueings take from a bad input (the caller flags it).
pub(crate) fn finite_or_rest(
    specific_force: [Real; 3],
    angular_velocity: [Real; 3],
    gravity: Real,
) -> ([Real; 3], [Real; 3]) {
    if specific_force
        .iter()
        .chain(&angular_velocity)
        .all(|v| v.is_finite())
    {
        (specific_force, angular_velocity)
    } else {
        ([0.0, 0.0, gravity], [0.0; 3])
    }
}

/// The classical washout filter, run tick by tick.
#[derive(Debug, Clone)]
pub struct Washout {
    params: CueingParams,
    period: Real,
    translational: [Filter; 3],
    tilt: [Filter; 2],
    rotational: [Filter; 3],
    tilt_angles: [Real; 2],
    tilt_rates: [Real; 2],
    turntable: Option<[Real; 2]>,
}

impl Washout {
    /// A washout at tick period `period` (s); `turntable` sends yaw to a continuous turntable.
    ///
    /// # Errors
    /// For invalid parameters or a non-positive period.
    pub fn new(params: CueingParams, period: Real, turntable: bool) -> Result<Self> {
        params.validate()?;
        if !(period.is_finite() && period > 0.0) {
            return Err(Error::InvalidInput {
                what: "cueing period".into(),
                reason: "must be a positive number of seconds".into(),
            });
        }
        let (w, z, wb) = (
            params.translational_break,
            params.translational_damping,
            params.return_break,
        );
        // (s² + 2ζω s + ω²)(s + ω_b) = s³ + (2ζω + ω_b) s² + (ω² + 2ζω ω_b) s + ω² ω_b.
        let cubic = [w * w * wb, w * w + 2.0 * z * w * wb, 2.0 * z * w + wb];
        let (wl, zl) = (params.tilt_break, params.tilt_damping);
        let (wr, zr) = (params.rotational_break, params.rotational_damping);
        Ok(Self {
            params,
            period,
            translational: [Filter::canonical(&cubic, period); 3],
            tilt: [Filter::canonical(&[wl * wl, 2.0 * zl * wl], period); 2],
            rotational: [Filter::canonical(&[wr * wr, 2.0 * zr * wr], period); 3],
            tilt_angles: [0.0; 2],
            tilt_rates: [0.0; 2],
            turntable: turntable.then_some([0.0; 2]),
        })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &CueingParams {
        &self.params
    }

    /// Back to rest at home.
    pub fn reset(&mut self) {
        for f in self
            .translational
            .iter_mut()
            .chain(&mut self.tilt)
            .chain(&mut self.rotational)
        {
            f.reset();
        }
        self.tilt_angles = [0.0; 2];
        self.tilt_rates = [0.0; 2];
        if let Some(t) = &mut self.turntable {
            *t = [0.0; 2];
        }
    }

    /// One tick: the vehicle's specific force (m/s², vehicle frame) and angular velocity
    /// (rad/s) in, the platform's cue out. Non-finite inputs are taken as zero motion (`f =
    /// (0, 0, g)`, `ω = 0`); the caller flags them.
    pub fn step(&mut self, specific_force: [Real; 3], angular_velocity: [Real; 3]) -> Cue {
        let p = self.params;
        let g = p.gravity;
        let (f, w) = finite_or_rest(specific_force, angular_velocity, g);
        let limit = |v: Real, l: Real| v.clamp(-l, l);
        // Translational channel (gravity off the vertical).
        let mut position = [0.0; 3];
        let mut velocity = [0.0; 3];
        let mut scaled = [0.0; 3];
        for k in 0..3 {
            let raw = if k == 2 { f[2] - g } else { f[k] };
            scaled[k] = limit(p.translational_scale[k] * raw, p.translational_limit);
            self.translational[k].step(scaled[k]);
            position[k] = self.translational[k].state(1);
            velocity[k] = self.translational[k].state(2);
        }
        // Tilt coordination: low-passed x, y specific force → tilt, limited and rate-limited.
        let mut tilt_target = [0.0; 2];
        for (k, filter) in self.tilt.iter_mut().enumerate() {
            filter.step(scaled[k]);
            let sustained = p.tilt_break * p.tilt_break * filter.state(0);
            tilt_target[k] = limit((sustained / g).atan(), p.tilt_max);
        }
        // [roll, pitch]: roll = atan(f_y/g), pitch = -atan(f_x/g).
        let targets = [tilt_target[1], -tilt_target[0]];
        // Towards the target at most at the rate and acceleration limits, braking to arrive
        // at rest.
        let (t, a_max) = (self.period, p.tilt_acceleration_max);
        for k in 0..2 {
            let to_go = targets[k] - self.tilt_angles[k];
            let stop = |d: Real| stopping_speed(d, a_max, t);
            let wanted = (to_go / t)
                .clamp(-stop(-to_go), stop(to_go))
                .clamp(-p.tilt_rate_max, p.tilt_rate_max);
            let v = self.tilt_rates[k];
            let rate = wanted.clamp(v - a_max * t, v + a_max * t);
            self.tilt_angles[k] += rate * t;
            self.tilt_rates[k] = rate;
        }
        // Rotational channel.
        let mut angles = [0.0; 3];
        let mut rates = [0.0; 3];
        for k in 0..3 {
            let u = limit(p.rotational_scale[k] * w[k], p.rotational_limit);
            if k == 2 && self.turntable.is_some() {
                continue;
            }
            self.rotational[k].step(u);
            angles[k] = self.rotational[k].state(1);
            rates[k] = self.rotational[k].highest_derivative(u);
        }
        let mut turntable = [0.0; 2];
        if let Some(t) = &mut self.turntable {
            // The turntable has unlimited travel: it follows the heading one to one.
            let rate = w[2];
            t[0] += rate * self.period;
            t[1] = rate;
            turntable = *t;
        }
        let pose = Pose::new(
            position[0],
            position[1],
            position[2],
            angles[0] + self.tilt_angles[0],
            angles[1] + self.tilt_angles[1],
            angles[2],
        );
        Cue {
            pose,
            rates: [
                velocity[0],
                velocity[1],
                velocity[2],
                rates[0] + self.tilt_rates[0],
                rates[1] + self.tilt_rates[1],
                rates[2],
            ],
            turntable,
        }
    }
}
