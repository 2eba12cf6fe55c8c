//! The washout filter against its transfer functions and the classical behaviour: a step in
//! specific force moves the platform and washes back, a sustained one is held as tilt.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;

use trislide::cueing::{CueingParams, Filter, Washout};

type C = nalgebra::Complex<f64>;

/// Steady-state gain and phase of `output` against `sin(ω t)` over the last whole cycles (least
/// squares on sin and cos).
fn fit(samples: &[(f64, f64)], omega: f64) -> C {
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(t, y) in samples {
        let (s, c) = (omega * t).sin_cos();
        ss += s * s;
        sc += s * c;
        cc += c * c;
        ys += y * s;
        yc += y * c;
    }
    let det = ss * cc - sc * sc;
    let a = (ys * cc - yc * sc) / det; // coefficient of sin
    let b = (yc * ss - ys * sc) / det; // coefficient of cos
    // a sin + b cos = Re[(a - i b)... ] → gain·sin(ωt + φ): gain e^{iφ} = a + i b.
    C::new(a, b)
}

fn response(
    mut filter: Filter,
    output: &dyn Fn(&Filter, f64) -> f64,
    omega: f64,
    period: f64,
) -> C {
    // Long enough for the slowest pole (0.25 rad/s) to die out: 60 s, then 10 whole cycles.
    let cycle = std::f64::consts::TAU / omega;
    let settle = (60.0 / cycle).ceil() * cycle;
    let n = ((settle + 10.0 * cycle) / period) as usize;
    let mut samples = Vec::new();
    for k in 0..n {
        let t = k as f64 * period;
        let u = (omega * t).sin();
        // The output at t depends on the state after the input held over [t - T, t).
        samples.push((t, output(&filter, u)));
        filter.step(u);
    }
    let tail = (settle / period) as usize;
    fit(&samples[tail..], omega)
}

/// Each filter's steady-state response to a sinusoid is its transfer function `H(jω)` times
/// the zero-order hold's `e^{-jωT/2}`, to 1e-3 relative.
#[test]
fn filters_follow_their_transfer_functions() {
    let p = CueingParams::default();
    let period = 1e-3;
    let (w, z, wb) = (
        p.translational_break,
        p.translational_damping,
        p.return_break,
    );
    let cubic = [w * w * wb, w * w + 2.0 * z * w * wb, 2.0 * z * w + wb];
    let (wr, zr) = (p.rotational_break, p.rotational_damping);
    let (wl, zl) = (p.tilt_break, p.tilt_damping);
    type Transfer = Box<dyn Fn(C) -> C>;
    type Output = Box<dyn Fn(&Filter, f64) -> f64>;
    let cases: Vec<(&str, Filter, Output, Transfer)> = vec![
        (
            "translational position",
            Filter::canonical(&cubic, period),
            Box::new(|f, _| f.state(1)),
            Box::new(move |s| s / ((s * s + s * (2.0 * z * w) + w * w) * (s + wb))),
        ),
        (
            "rotational angle",
            Filter::canonical(&[wr * wr, 2.0 * zr * wr], period),
            Box::new(|f, _| f.state(1)),
            Box::new(move |s| s / (s * s + s * (2.0 * zr * wr) + wr * wr)),
        ),
        (
            "tilt low-pass",
            Filter::canonical(&[wl * wl, 2.0 * zl * wl], period),
            Box::new(move |f, _| wl * wl * f.state(0)),
            Box::new(move |s| C::new(wl * wl, 0.0) / (s * s + s * (2.0 * zl * wl) + wl * wl)),
        ),
    ];
    for (name, filter, output, transfer) in cases {
        for omega in [0.3, 1.0, 2.5, 6.0, 15.0] {
            let got = response(filter, &*output, omega, period);
            // The held input lags the sinusoid by half a period: e^{-jωT/2}.
            let want = transfer(C::new(0.0, omega)) * C::from_polar(1.0, -omega * period / 2.0);
            assert!(
                (got - want).norm() <= 2e-3 * want.norm(),
                "{name} at {omega} rad/s: {got} vs {want}"
            );
        }
    }
}

/// A 2 m/s² surge step for 15 s: the platform surges forward and washes back to home; the
/// sustained part is held as a nose-up pitch of atan(k f / g), reached at the tilt rate limit.
#[test]
fn a_step_moves_washes_back_and_is_held_as_tilt() {
    let p = CueingParams::default();
    let period = 1e-3;
    let mut washout = Washout::new(p, period, false).unwrap();
    let g = p.gravity;
    let mut peak = 0.0f64;
    let mut max_tilt_rate = 0.0f64;
    let mut last_pitch = 0.0;
    let mut at_12s = None;
    let mut before_end = 0.0;
    let mut last_x = 0.0;
    for k in 0..40_000 {
        let t = k as f64 * period;
        let f = if t < 15.0 { 2.0 } else { 0.0 };
        let cue = washout.step([f, 0.0, g], [0.0; 3]);
        peak = peak.max(cue.pose.x);
        max_tilt_rate = max_tilt_rate.max(((cue.pose.pitch - last_pitch) / period).abs());
        last_pitch = cue.pose.pitch;
        if (t - 12.0).abs() < 0.5 * period {
            at_12s = Some(cue);
        }
        if (t - 14.9).abs() < 0.5 * period {
            before_end = cue.pose.x;
        }
        last_x = cue.pose.x;
    }
    let held = at_12s.unwrap();
    assert!(peak > 0.01, "the platform surges forward: {peak}");
    // The return term (ω_b = 0.5 rad/s) brings it back: e^{-ω_b t} is 0.1 % after 14 s.
    assert!(
        before_end.abs() < 0.05 * peak,
        "washing back: {before_end} of {peak}"
    );
    let tilt = -(p.translational_scale[0] * 2.0 / g).atan();
    assert!(
        (held.pose.pitch - tilt).abs() < 1e-4,
        "{} vs {tilt}",
        held.pose.pitch
    );
    assert!(
        max_tilt_rate <= p.tilt_rate_max * (1.0 + 1e-9),
        "{max_tilt_rate}"
    );
    // 25 s after the step ends, everything is home again.
    assert!(last_pitch.abs() < 1e-6 && held.pose.y.abs() < 1e-12);
    assert!(last_x.abs() < 0.01 * peak, "{last_x}");
}

/// A sustained yaw rate: the platform turns and washes back; with a turntable the turntable
/// follows the heading and the platform's yaw stays at zero.
#[test]
fn yaw_washes_out_or_goes_to_the_turntable() {
    let p = CueingParams::default();
    let rate = 20f64.to_radians();
    let mut plain = Washout::new(p, 1e-3, false).unwrap();
    let mut table = Washout::new(p, 1e-3, true).unwrap();
    let (mut a, mut b) = (None, None);
    for _ in 0..20_000 {
        a = Some(plain.step([0.0, 0.0, p.gravity], [0.0, 0.0, rate]));
        b = Some(table.step([0.0, 0.0, p.gravity], [0.0, 0.0, rate]));
    }
    let (a, b) = (a.unwrap(), b.unwrap());
    assert!(a.pose.yaw.abs() < 1e-3, "{}", a.pose.yaw);
    assert_eq!(b.pose.yaw, 0.0);
    assert!(
        (b.turntable[0] - rate * 20.0).abs() < 1e-9,
        "{:?}",
        b.turntable
    );
    assert!((b.turntable[1] - rate).abs() < 1e-12);
}

#[test]
fn bad_parameters_name_their_key() {
    let p = CueingParams {
        tilt_break: -1.0,
        ..CueingParams::default()
    };
    assert!(
        Washout::new(p, 1e-3, false)
            .unwrap_err()
            .to_string()
            .contains("cueing.tilt_break_rad_s")
    );
    assert!(Washout::new(CueingParams::default(), 0.0, false).is_err());
    // Non-finite inputs are taken as no motion.
    let mut w = Washout::new(CueingParams::default(), 1e-3, false).unwrap();
    let cue = w.step([f64::NAN, 0.0, 9.8], [0.0, f64::INFINITY, 0.0]);
    assert!(cue.pose.to_array().iter().all(|v| v.is_finite()));
}

/// A tilt starts and stops within the tilt acceleration limit (no rate step): on the
/// built-in drive (53 s) the joints' acceleration stays small and so does their jerk (with
/// the tilt's rate stepping within a tick, the legs took 6.9 m/s² and up to 6 500 m/s³ at
/// every start and end of a tilt).
#[test]
fn the_washouts_set_points_are_smooth() {
    use trislide::drive::offline::{cue_run, drive_options, scenario};
    let machine = trislide::Machine::paper_optimum();
    let o = drive_options(&machine, 1000.0, 2.0, 0.1, false).unwrap();
    let samples = scenario("drive").unwrap();
    let run = cue_run(&machine, &samples, &o, false).unwrap();
    let t = o.period;
    let (largest_acceleration, largest_jerk) =
        common::largest_joint_acceleration_and_jerk(&run.points, t);
    assert!(
        largest_acceleration < 1.5 && largest_jerk < 2000.0,
        "joint acceleration up to {largest_acceleration:.2} m/s², jerk up to {largest_jerk:.0} m/s³"
    );
    // The tilt keeps its limits (the drive's vehicle turns only in yaw: roll and pitch
    // rates are the tilt's).
    let p = machine.cueing;
    let mut w = Washout::new(p, t, false).unwrap();
    let (start, end) = (samples[0].0, samples[samples.len() - 1].0);
    let (mut rate, mut acceleration, mut previous) = (0.0f64, 0.0f64, [0.0; 2]);
    for n in 0..((end - start) / t) as usize {
        let (f, wv) = trislide::drive::offline::vehicle_at(&samples, start + n as f64 * t);
        let cue = w.step(f, wv.map(f64::to_radians));
        for k in 0..2 {
            let r = cue.rates[3 + k];
            rate = rate.max(r.abs());
            acceleration = acceleration.max(((r - previous[k]) / t).abs());
            previous[k] = r;
        }
    }
    assert!(
        rate <= p.tilt_rate_max * (1.0 + 1e-9) && rate > 0.9 * p.tilt_rate_max,
        "{rate}"
    );
    assert!(
        acceleration <= p.tilt_acceleration_max * (1.0 + 1e-9),
        "{} °/s²",
        acceleration.to_degrees()
    );
}
