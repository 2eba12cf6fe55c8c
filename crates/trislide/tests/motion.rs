//! Motions: profiles reach their targets smoothly, sinusoids have their analytic derivatives,
//! and estimated derivatives of sampled poses stay within the documented error.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use trislide::Pose;
use trislide::motion::{Motion, Move, PoseSample, Profile, Sinusoid, estimate_derivatives};

fn profiles() -> [Profile; 3] {
    [
        Profile::Quintic,
        Profile::JerkLimited {
            acceleration_fraction: 0.3,
            jerk_fraction: 0.25,
        },
        Profile::JerkLimited {
            acceleration_fraction: 0.5,
            jerk_fraction: 0.5,
        },
    ]
}

/// Each profile goes from 0 to 1 at rest at both ends, its derivatives are the derivatives of
/// its values (central differences), and it is continuous in value, rate and acceleration
/// (the jerk-limited one: acceleration continuous, jerk bounded).
#[test]
fn profiles_are_smooth_rest_to_rest() {
    for p in profiles() {
        let [s0, v0, a0] = p.evaluate(0.0);
        let [s1, v1, a1] = p.evaluate(1.0);
        assert!(s0.abs() < 1e-15 && (s1 - 1.0).abs() < 1e-12, "{p:?}");
        assert!(v0.abs() < 1e-12 && v1.abs() < 1e-12, "{p:?}");
        assert!(a0.abs() < 1e-12 && a1.abs() < 1e-9, "{p:?}: {a0} {a1}");
        let h = 1e-6;
        let mut last = p.evaluate(0.0);
        for k in 1..2000 {
            let tau = k as f64 / 2000.0;
            let [s, v, a] = p.evaluate(tau);
            let (sp, sm) = (p.evaluate(tau + h), p.evaluate(tau - h));
            assert!(
                (v - (sp[0] - sm[0]) / (2.0 * h)).abs() < 1e-6,
                "{p:?} rate at {tau}"
            );
            assert!(
                (a - (sp[1] - sm[1]) / (2.0 * h)).abs() < 1e-4,
                "{p:?} accel at {tau}"
            );
            // Continuity between neighbouring samples.
            assert!(
                (s - last[0]).abs() < 5e-3
                    && (v - last[1]).abs() < 5e-2
                    && (a - last[2]).abs() < 1.0,
                "{p:?} jump at {tau}"
            );
            last = [s, v, a];
        }
    }
}

/// The jerk-limited profile's peaks: cruise speed 1/(1 - t_a), acceleration v/(t_a - t_j).
#[test]
fn jerk_limited_peaks_are_as_designed() {
    let p = Profile::JerkLimited {
        acceleration_fraction: 0.3,
        jerk_fraction: 0.25,
    };
    let (ta, tj) = (0.3, 0.075);
    let v = 1.0 / (1.0 - ta);
    assert!((p.evaluate(0.5)[1] - v).abs() < 1e-12);
    assert!((p.evaluate(0.15)[2] - v / (ta - tj)).abs() < 1e-9);
}

/// A chain of moves with dwells, plus a sinusoid on top.
#[test]
fn moves_chain_and_sines_add() {
    let a = Pose::from_mm_deg([50.0, 0.0, 20.0, 0.0, 5.0, 0.0]);
    let b = Pose::from_mm_deg([-30.0, 40.0, 0.0, 3.0, 0.0, -10.0]);
    let motion = Motion {
        start: Pose::HOME,
        moves: vec![
            Move {
                to: a,
                duration: 2.0,
                profile: Profile::Quintic,
                dwell: 0.5,
            },
            Move {
                to: b,
                duration: 1.5,
                profile: profiles()[1],
                dwell: 0.0,
            },
        ],
        sines: vec![Sinusoid {
            axis: 2,
            amplitude: 0.01,
            frequency: 1.0,
            phase: 0.0,
            offset: 0.002,
        }],
    };
    motion.validate().unwrap();
    assert!((motion.moves_duration() - 4.0).abs() < 1e-15);
    let at = |t: f64| motion.sample(t);
    // Mid-dwell: at a, at rest (apart from the sinusoid on z).
    let dwell = at(2.25);
    for k in [0, 1, 3, 4, 5] {
        assert!((dwell.pose.to_array()[k] - a.to_array()[k]).abs() < 1e-15);
        assert_eq!(dwell.rates[k], 0.0);
    }
    let z = a.z + 0.002 + 0.01 * (std::f64::consts::TAU * 2.25).sin();
    assert!((dwell.pose.z - z).abs() < 1e-15);
    let end = at(10.0);
    assert!((end.pose.x - b.x).abs() < 1e-15 && (end.pose.yaw - b.yaw).abs() < 1e-15);
    // Derivatives are those of the poses.
    for t in [0.3, 1.0, 2.7, 3.3] {
        let h = 1e-6;
        let (p, m, s) = (at(t + h), at(t - h), at(t));
        for k in 0..6 {
            let rate = (p.pose.to_array()[k] - m.pose.to_array()[k]) / (2.0 * h);
            assert!((s.rates[k] - rate).abs() < 1e-7, "t {t} axis {k}");
            let accel = (p.rates[k] - m.rates[k]) / (2.0 * h);
            assert!((s.accelerations[k] - accel).abs() < 1e-5, "t {t} axis {k}");
        }
    }
    // Bad terms are errors naming them.
    let mut bad = motion.clone();
    bad.moves[1].duration = 0.0;
    assert!(bad.validate().unwrap_err().to_string().contains("move 2"));
    let mut bad = motion.clone();
    bad.sines[0].axis = 6;
    assert!(bad.validate().unwrap_err().to_string().contains("sine 1"));
}

/// Estimated rates and accelerations of a sampled sinusoid stay within the documented error:
/// `A ω³ h²/3` for rates, `A ω⁴ h²/12` inside and `A ω³ h` at the ends for accelerations;
/// and they converge at second order.
#[test]
fn estimated_derivatives_stay_within_their_error() {
    let (amplitude, frequency) = (0.05, 1.7);
    let w = std::f64::consts::TAU * frequency;
    let exact = Motion {
        sines: vec![Sinusoid {
            axis: 4,
            amplitude,
            frequency,
            phase: 0.3,
            offset: 0.0,
        }],
        ..Motion::default()
    };
    let mut errors = Vec::new();
    for rate in [250.0, 500.0, 1000.0] {
        let h = 1.0 / rate;
        let truth = exact.samples(2.0, rate).unwrap();
        let mut estimated: Vec<PoseSample> = truth
            .iter()
            .map(|s| PoseSample {
                rates: [0.0; 6],
                accelerations: [0.0; 6],
                ..*s
            })
            .collect();
        estimate_derivatives(&mut estimated, false, false).unwrap();
        let n = truth.len();
        let mut worst_inner = 0.0f64;
        for k in 0..n {
            let rate_error = (estimated[k].rates[4] - truth[k].rates[4]).abs();
            assert!(
                rate_error <= amplitude * w.powi(3) * h * h / 3.0,
                "rate at {k}: {rate_error}"
            );
            let accel_error = (estimated[k].accelerations[4] - truth[k].accelerations[4]).abs();
            let bound = if k == 0 || k == n - 1 {
                amplitude * w.powi(3) * h
            } else {
                amplitude * w.powi(4) * h * h / 12.0
            };
            assert!(
                accel_error <= bound * 1.0001,
                "accel at {k}: {accel_error} > {bound}"
            );
            if k > 0 && k < n - 1 {
                worst_inner = worst_inner.max(accel_error);
            }
        }
        errors.push(worst_inner);
        // Rates given, accelerations estimated from them.
        let mut half = truth.clone();
        for s in &mut half {
            s.accelerations = [0.0; 6];
        }
        estimate_derivatives(&mut half, true, false).unwrap();
        assert!(
            (half[n / 2].accelerations[4] - truth[n / 2].accelerations[4]).abs()
                < amplitude * w.powi(4) * h * h / 3.0
        );
    }
    // Second order: halving h quarters the error.
    assert!(
        errors[1] < errors[0] / 3.5 && errors[2] < errors[1] / 3.5,
        "{errors:?}"
    );
}

#[test]
fn bad_trajectories_are_errors() {
    let s = Motion::default().sample(0.0);
    let mut two = vec![s, PoseSample { t: 0.1, ..s }];
    assert!(estimate_derivatives(&mut two, false, false).is_err());
    let mut backwards = vec![s, PoseSample { t: 0.1, ..s }, PoseSample { t: 0.1, ..s }];
    let error = estimate_derivatives(&mut backwards, false, false)
        .unwrap_err()
        .to_string();
    assert!(error.contains("sample 3"), "{error}");
    assert!(Motion::default().samples(1.0, 0.0).is_err());
}
