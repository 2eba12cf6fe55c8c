//! Platform motions for the dynamics: sums of per-axis sinusoids, point-to-point
//! moves, and sampled trajectories whose rates and accelerations are estimated when absent.
//!
//! A motion gives, at any time, the pose and the time derivatives of its six components
//! (`x, y, z` in m, `roll, pitch, yaw` in rad): [`PoseSample`]. [`crate::dynamics::MotionState`]
//! turns that into the platform's twist and its derivative.

use crate::dynamics::TurntableMotion;
use crate::error::{Error, Result};
use crate::math::Real;
use crate::pose::Pose;

/// A pose with the first and second time derivatives of its components (SI: m, rad, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSample {
    /// Time, s.
    pub t: Real,
    /// The pose (home-relative).
    pub pose: Pose,
    /// `[ẋ, ẏ, ż, roll̇, pitcḣ, yaẇ]`, m/s and rad/s.
    pub rates: [Real; 6],
    /// `[ẍ, ÿ, z̈, roll̈, pitc̈h, yaẅ]`, m/s² and rad/s².
    pub accelerations: [Real; 6],
}

impl PoseSample {
    /// As the dynamics' motion state.
    #[must_use]
    pub fn state(&self) -> crate::dynamics::MotionState {
        crate::dynamics::MotionState::from_pose_derivatives(
            self.pose,
            &self.rates,
            &self.accelerations,
        )
    }
}

/// `offset + amplitude · sin(2π frequency t + phase)` on one pose axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sinusoid {
    /// Pose axis: 0..6 for x, y, z, roll, pitch, yaw.
    pub axis: usize,
    /// Amplitude, m or rad.
    pub amplitude: Real,
    /// Frequency, Hz.
    pub frequency: Real,
    /// Phase, rad.
    pub phase: Real,
    /// Offset, m or rad.
    pub offset: Real,
}

/// The shape of a point-to-point move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// The minimum-jerk quintic `s = 10τ³ - 15τ⁴ + 6τ⁵` (zero rate and acceleration at both
    /// ends).
    Quintic,
    /// A jerk-limited ("double S") profile of the given duration: acceleration rises and falls
    /// at constant jerk, holds, the move cruises, and decelerates symmetrically.
    /// `acceleration_fraction` is the share of the duration spent accelerating (each of
    /// acceleration and deceleration; in (0, 0.5]), `jerk_fraction` the share of that spent at
    /// constant jerk (each of rise and fall; in (0, 0.5]).
    JerkLimited {
        /// Share of the move's duration spent accelerating, (0, 0.5].
        acceleration_fraction: Real,
        /// Share of the acceleration phase spent changing acceleration, (0, 0.5].
        jerk_fraction: Real,
    },
}

impl Profile {
    /// The normalised path `s(τ)` for `τ ∈ [0, 1]` and its first two derivatives by `τ`.
    #[must_use]
    pub fn evaluate(&self, tau: Real) -> [Real; 3] {
        let tau = tau.clamp(0.0, 1.0);
        match *self {
            Self::Quintic => {
                let (t2, t3) = (tau * tau, tau * tau * tau);
                [
                    t3 * (10.0 - 15.0 * tau + 6.0 * t2),
                    30.0 * t2 * (1.0 - 2.0 * tau + t2),
                    60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
                ]
            }
            Self::JerkLimited {
                acceleration_fraction,
                jerk_fraction,
            } => double_s(tau, acceleration_fraction, jerk_fraction),
        }
    }
}

/// The symmetric double-S profile on `[0, 1]` (unit time, unit distance): accelerating for
/// `ta`, of which `tj` at each end at constant jerk; cruising; the mirror image.
fn double_s(tau: Real, acceleration_fraction: Real, jerk_fraction: Real) -> [Real; 3] {
    let ta = acceleration_fraction;
    let tj = jerk_fraction * ta;
    // Distance = v (1 - ta) with v the cruise speed; a = v / (ta - tj); j = a / tj.
    let v = 1.0 / (1.0 - ta);
    let a = v / (ta - tj);
    let j = a / tj;
    // The acceleration phase from rest, as a function of time since the start.
    let accelerate = |t: Real| -> [Real; 3] {
        if t <= tj {
            [j * t * t * t / 6.0, j * t * t / 2.0, j * t]
        } else if t <= ta - tj {
            let (s1, v1) = (j * tj * tj * tj / 6.0, j * tj * tj / 2.0);
            let dt = t - tj;
            [s1 + v1 * dt + a * dt * dt / 2.0, v1 + a * dt, a]
        } else {
            // Mirror of the start: v(ta - x) = v - (j x²/2), for x = ta - t.
            let x = ta - t;
            let s_ta = v * ta / 2.0;
            [
                s_ta - v * x + j * x * x * x / 6.0,
                v - j * x * x / 2.0,
                j * x,
            ]
        }
    };
    if tau <= ta {
        accelerate(tau)
    } else if tau <= 1.0 - ta {
        [v * ta / 2.0 + v * (tau - ta), v, 0.0]
    } else {
        let [s, sd, sdd] = accelerate(1.0 - tau);
        [1.0 - s, sd, -sdd]
    }
}

/// A move from the previous pose (or the motion's start) to `to` in `duration` seconds along a
/// straight line in the six pose components, then a rest of `dwell` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// The target pose.
    pub to: Pose,
    /// Duration of the move, s (positive).
    pub duration: Real,
    /// Its shape.
    pub profile: Profile,
    /// Rest at the target afterwards, s.
    pub dwell: Real,
}

/// A motion: the start pose, a chain of point-to-point moves from it, and sinusoids added on
/// top (all zero by default: the platform rests at home).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Motion {
    /// The pose at `t = 0` (before any move).
    pub start: Pose,
    /// Point-to-point moves, one after the other from `t = 0`.
    pub moves: Vec<Move>,
    /// Sinusoids summed onto the moves.
    pub sines: Vec<Sinusoid>,
}

impl Motion {
    /// Checks every value: finite numbers, axes 0..6, positive durations, non-negative
    /// frequencies and dwells, profile fractions in (0, 0.5].
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the term at fault.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String, reason: &str| Error::InvalidInput {
            what,
            reason: reason.to_owned(),
        };
        self.start.ensure_finite("motion start")?;
        for (k, s) in self.sines.iter().enumerate() {
            let what = format!("sine {}", k + 1);
            if s.axis >= 6 {
                return Err(bad(what, "axis must be one of x, y, z, roll, pitch, yaw"));
            }
            if ![s.amplitude, s.frequency, s.phase, s.offset]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(bad(what, "every value must be a finite number"));
            }
            if s.frequency < 0.0 {
                return Err(bad(what, "the frequency must not be negative"));
            }
        }
        for (k, m) in self.moves.iter().enumerate() {
            let what = format!("move {}", k + 1);
            m.to.ensure_finite(&what)?;
            if !(m.duration.is_finite() && m.duration > 0.0) {
                return Err(bad(
                    what,
                    "the duration must be a positive number of seconds",
                ));
            }
            if !(m.dwell.is_finite() && m.dwell >= 0.0) {
                return Err(bad(what, "the dwell must be zero or more seconds"));
            }
            if let Profile::JerkLimited {
                acceleration_fraction,
                jerk_fraction,
            } = m.profile
            {
                let ok = |f: Real| f.is_finite() && f > 0.0 && f <= 0.5;
                if !ok(acceleration_fraction) || !ok(jerk_fraction) {
                    return Err(bad(
                        what,
                        "the acceleration and jerk fractions must be in (0, 0.5]",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The time the moves take (with their dwells), s.
    #[must_use]
    pub fn moves_duration(&self) -> Real {
        self.moves.iter().map(|m| m.duration + m.dwell).sum()
    }

    /// The pose and its derivatives at time `t` (s). Before 0 and after the moves the moves'
    /// part rests; the sinusoids run on.
    #[must_use]
    pub fn sample(&self, t: Real) -> PoseSample {
        let mut pose = self.start.to_array();
        let mut rates = [0.0; 6];
        let mut accelerations = [0.0; 6];
        let mut begin = 0.0;
        for m in &self.moves {
            let target = m.to.to_array();
            let end = begin + m.duration;
            if t >= end {
                pose = target;
            } else if t > begin {
                let [s, sd, sdd] = m.profile.evaluate((t - begin) / m.duration);
                for k in 0..6 {
                    let delta = target[k] - pose[k];
                    rates[k] = delta * sd / m.duration;
                    accelerations[k] = delta * sdd / (m.duration * m.duration);
                    pose[k] += delta * s;
                }
                break;
            } else {
                break;
            }
            begin = end + m.dwell;
        }
        for s in &self.sines {
            let w = std::f64::consts::TAU * s.frequency;
            let (sin, cos) = (w * t + s.phase).sin_cos();
            pose[s.axis] += s.offset + s.amplitude * sin;
            rates[s.axis] += s.amplitude * w * cos;
            accelerations[s.axis] -= s.amplitude * w * w * sin;
        }
        PoseSample {
            t,
            pose: Pose::from_array(pose),
            rates,
            accelerations,
        }
    }

    /// Samples at `rate` Hz from 0 to `duration` s inclusive.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-positive rate or duration, or more than 100 million
    /// samples.
    pub fn samples(&self, duration: Real, rate: Real) -> Result<Vec<PoseSample>> {
        if !(rate.is_finite() && rate > 0.0 && duration.is_finite() && duration >= 0.0) {
            return Err(Error::InvalidInput {
                what: "sampling".into(),
                reason: "the rate must be positive and the duration zero or more".into(),
            });
        }
        let n = (duration * rate + 1e-9).floor() as usize + 1;
        if n > 100_000_000 {
            return Err(Error::InvalidInput {
                what: "sampling".into(),
                reason: format!("{n} samples is too many (at most 100 million)"),
            });
        }
        Ok((0..n).map(|k| self.sample(k as Real / rate)).collect())
    }
}

/// Fills in the rates and accelerations of sampled poses by finite differences, where a
/// trajectory file does not give them.
///
/// Method (non-uniform 3-point differences, second order): at an inner sample with steps
/// `h₁ = t_k - t_(k-1)` and `h₂ = t_(k+1) - t_k`,
/// `ẋ ≈ [h₁² x_(k+1) - h₂² x_(k-1) + (h₂² - h₁²) x_k] / (h₁ h₂ (h₁ + h₂))` and
/// `ẍ ≈ 2 [h₁ x_(k+1) - (h₁ + h₂) x_k + h₂ x_(k-1)] / (h₁ h₂ (h₁ + h₂))`; at the two ends the
/// one-sided 3-point formulas. For a uniform step `h` the error is `h² x'''/6` in the rate and
/// `h² x''''/12` in the acceleration inside; at the two end samples the rate's error is
/// `h² x'''/3` and the acceleration's `h x'''` (first order: the end's acceleration is that of
/// the nearest three samples). A sinusoid of amplitude `A` and angular frequency `ω` sampled at
/// step `h` thus has its rate off by at most `A ω³ h²/3` and its acceleration by
/// `A ω⁴ h²/12` inside and `A ω³ h` at the ends. Rates are estimated only when `rates` is false, accelerations only when
/// `accelerations` is false; when only accelerations are missing they are the derivative of
/// the given rates.
///
/// # Errors
/// [`Error::InvalidInput`] for fewer than 3 samples, or times that do not increase (naming the
/// sample).
pub fn estimate_derivatives(
    samples: &mut [PoseSample],
    rates: bool,
    accelerations: bool,
) -> Result<()> {
    if rates && accelerations {
        return Ok(());
    }
    let n = samples.len();
    if n < 3 {
        return Err(Error::InvalidInput {
            what: "trajectory".into(),
            reason: format!(
                "{n} samples: at least 3 are needed to estimate rates and accelerations"
            ),
        });
    }
    for k in 1..n {
        if samples[k].t.is_nan() || samples[k].t <= samples[k - 1].t {
            return Err(Error::InvalidInput {
                what: format!("trajectory sample {}", k + 1),
                reason: format!(
                    "time {} s does not increase from the previous sample's {} s",
                    samples[k].t,
                    samples[k - 1].t
                ),
            });
        }
    }
    // Weights of x_(k-1), x_k, x_(k+1) for the first and second derivatives at sample k
    // (or, at the ends, at the first / last sample of the three).
    let weights = |t0: Real, t1: Real, t2: Real, at: Real| -> ([Real; 3], [Real; 3]) {
        // Lagrange basis on (t0, t1, t2), differentiated at `at`.
        let (d01, d02, d12) = (t0 - t1, t0 - t2, t1 - t2);
        let first = [
            ((at - t1) + (at - t2)) / (d01 * d02),
            ((at - t0) + (at - t2)) / (-d01 * d12),
            ((at - t0) + (at - t1)) / (d02 * d12),
        ];
        let second = [2.0 / (d01 * d02), 2.0 / (-d01 * d12), 2.0 / (d02 * d12)];
        (first, second)
    };
    let values: Vec<[Real; 6]> = samples.iter().map(|s| s.pose.to_array()).collect();
    let given_rates: Vec<[Real; 6]> = samples.iter().map(|s| s.rates).collect();
    for k in 0..n {
        let centre = k.clamp(1, n - 2);
        let (i0, i1, i2) = (centre - 1, centre, centre + 1);
        let (first, second) = weights(samples[i0].t, samples[i1].t, samples[i2].t, samples[k].t);
        for axis in 0..6 {
            if !rates {
                samples[k].rates[axis] = first[0] * values[i0][axis]
                    + first[1] * values[i1][axis]
                    + first[2] * values[i2][axis];
            }
            if !accelerations {
                samples[k].accelerations[axis] = if rates {
                    first[0] * given_rates[i0][axis]
                        + first[1] * given_rates[i1][axis]
                        + first[2] * given_rates[i2][axis]
                } else {
                    second[0] * values[i0][axis]
                        + second[1] * values[i1][axis]
                        + second[2] * values[i2][axis]
                };
            }
        }
    }
    Ok(())
}

/// A turntable's rate and acceleration at sampled times (s) from its angles (rad), and its
/// rates (rad/s) and accelerations (rad/s²) where given: what is not given by the same
/// second-order differences as the pose's ([`estimate_derivatives`]).
///
/// # Errors
/// For fewer than three samples or times that do not increase.
pub fn turntable_derivatives(
    times: &[f64],
    angles: &[f64],
    rates: Option<&[f64]>,
    accelerations: Option<&[f64]>,
) -> Result<Vec<TurntableMotion>> {
    // One pose axis carries the angle through the pose's differences.
    let mut carrier: Vec<PoseSample> = times
        .iter()
        .enumerate()
        .map(|(k, &t)| PoseSample {
            t,
            pose: Pose::new(angles[k], 0.0, 0.0, 0.0, 0.0, 0.0),
            rates: [rates.map_or(0.0, |r| r[k]), 0.0, 0.0, 0.0, 0.0, 0.0],
            accelerations: [accelerations.map_or(0.0, |a| a[k]), 0.0, 0.0, 0.0, 0.0, 0.0],
        })
        .collect();
    estimate_derivatives(&mut carrier, rates.is_some(), accelerations.is_some())?;
    Ok(carrier
        .iter()
        .map(|s| TurntableMotion {
            rate: s.rates[0],
            acceleration: s.accelerations[0],
        })
        .collect())
}
