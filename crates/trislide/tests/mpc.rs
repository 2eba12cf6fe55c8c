//! The predictive cueing: what [`judge`] measures (against closed forms), the `[mpc]` table,
//! and the predictive cueing against the washout on the built-in scenarios, judged by what
//! the rider perceives of the set-points alone.
#![cfg(all(feature = "mpc", feature = "toml"))]
#![allow(clippy::unwrap_used, clippy::expect_used)]

use trislide::drive::cueing::Cue;
use trislide::drive::mpc::{MpcCueing, MpcOptions, MpcParams, Solving};
use trislide::drive::offline::{CueRun, Judgement, cue_run, drive_options, judge, scenario};
use trislide::drive::perception::PerceptionParams;
use trislide::drive::{DriveOptions, SetPoint, status};
use trislide::{Error, Machine, Pose, is_reachable, joint_vector};

const G: f64 = 9.80665;

fn options(machine: &Machine, mpc: Option<Solving>) -> DriveOptions {
    let mut o = drive_options(machine, 1000.0, 2.0, 0.1, false).unwrap();
    o.mpc = mpc.map(|solving| MpcOptions {
        params: machine.mpc,
        perception: machine.perception,
        solving,
    });
    o
}

fn cued(name: &str, mpc: bool, preview: bool) -> (CueRun, Judgement) {
    cued_on(&Machine::paper_optimum(), name, mpc, preview)
}

fn cued_on(machine: &Machine, name: &str, mpc: bool, preview: bool) -> (CueRun, Judgement) {
    cued_samples(machine, &scenario(name).unwrap(), mpc, preview)
}

/// The washout's or the predictive cueing's run of vehicle samples, judged.
fn cued_samples(
    machine: &Machine,
    samples: &[(f64, [f64; 3], [f64; 3])],
    mpc: bool,
    preview: bool,
) -> (CueRun, Judgement) {
    let o = options(machine, mpc.then_some(Solving::Inline));
    let run = cue_run(machine, samples, &o, preview).unwrap();
    let j = judge(
        machine,
        &PerceptionParams::default(),
        &run.points,
        samples,
        o.period,
    )
    .unwrap();
    (run, j)
}

/// The ticks the set-point generator's limiter acted on.
fn limited_ticks(run: &CueRun) -> usize {
    run.points
        .iter()
        .filter(|p| {
            p.status & (status::WORKSPACE_LIMIT | status::SPEED_LIMIT | status::ACCELERATION_LIMIT)
                != 0
        })
        .count()
}

/// Set-points of a prescribed pose motion, 1 kHz, joints by the IK.
fn points(machine: &Machine, pose: impl Fn(f64) -> Pose, seconds: f64) -> Vec<SetPoint> {
    (0..(seconds * 1000.0) as usize)
        .map(|k| {
            let t = k as f64 / 1000.0;
            let p = pose(t);
            SetPoint {
                t,
                joints: joint_vector(&machine.platform, &p).unwrap(),
                rates: joint_vector(&machine.platform, &Pose::HOME).unwrap(),
                pose: p,
                turntable: [0.0; 2],
                status: status::ENGAGED,
            }
        })
        .collect()
}

#[test]
fn judge_finds_no_error_where_the_platform_gives_the_vehicles_motion() {
    let machine = Machine::paper_optimum();
    let perception = PerceptionParams::default();
    // A constant pitch: gravity in the head's frame is g (-sin θ, 0, cos θ) (SPEC's pose
    // convention), which a vehicle braking at g sin θ with g cos θ of vertical feels too.
    let theta = 8f64.to_radians();
    let still = points(&machine, |_| Pose::new(0.0, 0.0, 0.0, 0.0, theta, 0.0), 4.0);
    let vehicle = vec![
        (0.0, [-G * theta.sin(), 0.0, G * theta.cos()], [0.0; 3]),
        (4.0, [-G * theta.sin(), 0.0, G * theta.cos()], [0.0; 3]),
    ];
    let j = judge(&machine, &perception, &still, &vehicle, 1e-3).unwrap();
    assert!(j.specific_force.peak < 1e-6, "{j:?}");
    assert!(j.angular_velocity.peak < 1e-9, "{j:?}");
    assert!((j.peak_tilt - theta).abs() < 1e-12);
    // A surge sine x = A sin ωt: the head accelerates by -A ω² sin ωt; and a roll sine
    // φ = B sin ωt turns the head at B ω cos ωt about x. The central differences leave an
    // error of order (ωT)², far below the signals.
    let (a, b, w) = (0.05, 3f64.to_radians(), 2.0 * std::f64::consts::PI);
    let surge = points(
        &machine,
        |t| Pose::new(a * (w * t).sin(), 0.0, 0.0, 0.0, 0.0, 0.0),
        3.0,
    );
    let vehicle: Vec<_> = (0..3000)
        .map(|k| {
            let t = k as f64 / 1000.0;
            (t, [-a * w * w * (w * t).sin(), 0.0, G], [0.0; 3])
        })
        .collect();
    let j = judge(&machine, &perception, &surge, &vehicle, 1e-3).unwrap();
    assert!(j.specific_force.peak < 1e-3 * a * w * w, "{j:?}");
    // The surge moved the carriages: some travel used, none over.
    assert!(j.travel_used.iter().any(|v| *v > 0.05) && j.travel_used.iter().all(|v| *v < 1.0));
    let h = perception.head.z;
    let roll = points(
        &machine,
        |t| Pose::new(0.0, 0.0, 0.0, b * (w * t).sin(), 0.0, 0.0),
        3.0,
    );
    let vehicle: Vec<_> = (0..3000)
        .map(|k| {
            let t = k as f64 / 1000.0;
            let phi = b * (w * t).sin();
            let (rate, accel) = (b * w * (w * t).cos(), -b * w * w * (w * t).sin());
            // The head at height h above {P}'s origin swings about x: tangential -h φ̈ and
            // centripetal h φ̇² in the head's frame, gravity g (0, sin φ, cos φ).
            (
                t,
                [
                    0.0,
                    G * phi.sin() - h * accel,
                    G * phi.cos() - h * rate * rate,
                ],
                [rate.to_degrees(), 0.0, 0.0],
            )
        })
        .collect();
    let j = judge(&machine, &perception, &roll, &vehicle, 1e-3).unwrap();
    assert!(j.angular_velocity.peak < 1e-3 * b * w, "{j:?}");
    assert!(j.specific_force.peak < 1e-3 * G * b, "{j:?}");
}

#[test]
fn a_still_platform_is_judged_as_the_issue_measured_it() {
    // A platform that stays at home feels nothing: its error is the vehicle's perceived
    // motion itself. These are the numbers the washout was first measured against.
    let machine = Machine::paper_optimum();
    for (name, force, angular) in [("braking", 9.37, 0.0), ("cornering", 6.34, 5.90)] {
        let samples = scenario(name).unwrap();
        let n = ((samples.last().unwrap().0 - samples[0].0) * 1000.0) as f64 / 1000.0;
        let still = points(&machine, |_| Pose::HOME, n);
        let j = judge(
            &machine,
            &PerceptionParams::default(),
            &still,
            &samples,
            1e-3,
        )
        .unwrap();
        assert!((j.specific_force.rms - force).abs() < 0.01, "{name}: {j:?}");
        assert!(
            (j.angular_velocity.rms.to_degrees() - angular).abs() < 0.01,
            "{name}: {j:?}"
        );
    }
}

#[test]
fn growing_steps_start_at_the_first_step_and_end_at_the_horizon() {
    // Equal steps: round(horizon / step) of them, each the step.
    let equal = MpcParams {
        step_growth: 1.0,
        ..MpcParams::default()
    };
    assert_eq!(equal.step_lengths(), vec![0.2; 20]);
    // The defaults: seven steps growing by 1.35 from 0.2 s, scaled to end at the 4 s:
    // 0.2 (1.35⁷ − 1) / 0.35 = 4.098 s unscaled, so the first 0.1952 s and the last 1.35⁶
    // times it, 1.1816 s.
    let lengths = MpcParams::default().step_lengths();
    assert_eq!(lengths.len(), 7);
    assert!(
        (lengths[0] - 0.1952).abs() < 1e-4 && (lengths[6] - 1.1816).abs() < 1e-4,
        "{lengths:?}"
    );
    // Growing: each step `growth` times the one before, all scaled to end at the horizon,
    // the count the one whose unscaled lengths come nearest it.
    for (step, growth, horizon) in [
        (0.2, 1.25, 3.0),
        (0.2, 1.2, 3.0),
        (0.1, 1.4, 3.0),
        (0.05, 2.0, 2.0),
    ] {
        let p = MpcParams {
            step,
            step_growth: growth,
            horizon,
            ..MpcParams::default()
        };
        let lengths = p.step_lengths();
        let n = lengths.len();
        assert_eq!(n, p.steps());
        assert!((lengths.iter().sum::<f64>() - horizon).abs() < 1e-12);
        for k in 1..n {
            assert!((lengths[k] / lengths[k - 1] - growth).abs() < 1e-12);
        }
        let unscaled = |m: usize| step * (growth.powi(m as i32) - 1.0) / (growth - 1.0);
        assert!(
            (unscaled(n) - horizon).abs() <= (unscaled(n - 1) - horizon).abs()
                && (unscaled(n) - horizon).abs() <= (unscaled(n + 1) - horizon).abs(),
            "{step} {growth}: {n} steps"
        );
        assert!((lengths[0] / step - 1.0).abs() < 0.5 * (growth - 1.0));
    }
    assert_eq!(
        MpcParams {
            step: 0.2,
            step_growth: 1.2,
            horizon: 3.0,
            ..MpcParams::default()
        }
        .steps(),
        8
    );
}

#[test]
fn with_other_steps_the_plans_keep_the_limits_and_cue_the_stop() {
    // Fifteen equal steps, and eight growing from 0.2 s, over the 3 s: every set-point
    // within the limits, the stop felt better than with the washout.
    let (_, washout) = cued("braking", false, false);
    for growth in [1.0, 1.2] {
        let mut machine = Machine::paper_optimum();
        machine.mpc.horizon = 3.0;
        machine.mpc.step_growth = growth;
        let (run, j) = cued_on(&machine, "braking", true, false);
        reachable_and_level(&run, &j, &machine);
        assert!(
            j.specific_force.rms < washout.specific_force.rms,
            "{growth}"
        );
    }
    let mut machine = Machine::paper_optimum();
    machine.mpc.horizon = 3.0;
    machine.mpc.step_growth = 1.2;
    let plan_of_eight =
        trislide::drive::mpc::Plan::at_rest(0.0, &machine.mpc.step_lengths(), [0.0; 7]);
    assert_eq!(plan_of_eight.boundaries.len(), 9);
    assert!((plan_of_eight.end() - 3.0).abs() < 1e-12);
}

#[test]
fn the_mpc_table_reads_writes_and_names_its_keys() {
    let base = Machine::paper_optimum().to_toml();
    let text = format!(
        "{base}\n[mpc]\nhorizon_s = 2.4\nstep_growth = 1.25\nangular_velocity_weight = [2.0, 2.0, 0.5]\n"
    );
    let m = Machine::from_toml_str(&text).unwrap();
    assert_eq!(m.mpc.horizon, 2.4);
    assert!((m.mpc.angular_velocity_weight[2] - 0.5 / 1f64.to_radians().powi(2)).abs() < 1e-6);
    assert_eq!(m.mpc.step, MpcParams::default().step);
    let written = m.to_toml();
    assert!(
        written.contains("[mpc]") && written.contains("horizon_s = 2.4"),
        "{written}"
    );
    let again = Machine::from_toml_str(&written).unwrap();
    assert_eq!(again.mpc.horizon, m.mpc.horizon);
    assert_eq!(m.mpc.step_growth, 1.25);
    assert_eq!(again.mpc.step_growth, 1.25);
    assert!((again.mpc.angular_velocity_weight[0] - m.mpc.angular_velocity_weight[0]).abs() < 1e-9);
    // The tilt rates: `inf` for no bound, written back as it was read.
    let text = format!("{base}\n[mpc]\ntilt_rate_max_deg_s = [inf, 2.5]\n");
    let m = Machine::from_toml_str(&text).unwrap();
    assert_eq!(m.mpc.tilt_rate_max[0], None);
    assert!((m.mpc.tilt_rate_max[1].unwrap() - 2.5f64.to_radians()).abs() < 1e-15);
    let written = m.to_toml();
    assert!(
        written.contains("tilt_rate_max_deg_s = [inf, 2.5]"),
        "{written}"
    );
    assert_eq!(Machine::from_toml_str(&written).unwrap().mpc, m.mpc);
    // No rotation passed: 0, written back.
    let m = Machine::from_toml_str(&format!("{base}\n[mpc]\nrotation_pass_hz = 0.0\n")).unwrap();
    assert_eq!(m.mpc.rotation_pass_hz, 0.0);
    let written = m.to_toml();
    assert!(written.contains("rotation_pass_hz = 0.0"), "{written}");
    assert_eq!(Machine::from_toml_str(&written).unwrap().mpc, m.mpc);
    // A decaying reference: written back, and read back the same.
    let m = Machine::from_toml_str(&format!(
        "{base}\n[mpc]\nreference_decay_s = [inf, 1.5, inf, 2.0, inf, inf]\n"
    ))
    .unwrap();
    let held = f64::INFINITY;
    assert_eq!(m.mpc.reference_decay, [held, 1.5, held, 2.0, held, held]);
    let written = m.to_toml();
    assert!(
        written.contains("reference_decay_s = [inf, 1.5, inf, 2.0, inf, inf]"),
        "{written}"
    );
    assert_eq!(Machine::from_toml_str(&written).unwrap().mpc, m.mpc);
    // At the defaults, no [mpc] table is written.
    assert!(!Machine::paper_optimum().to_toml().contains("[mpc]"));
    for (table, key) in [
        ("horizon = 3.0", "horizon"),
        ("horizon_s = 0.3\nstep_s = 0.2", "mpc.horizon_s"),
        ("step_s = -1.0", "mpc.step_s"),
        ("rate_hz = 2.0", "mpc.rate_hz"),
        (
            "home_weight = [1.0, 1.0, 1.0, 1.0, 1.0, -1.0]",
            "mpc.home_weight",
        ),
        (
            "specific_force_weight = [0.0, 0.0, 0.0]\nangular_velocity_weight = [0.0, 0.0, 0.0]",
            "mpc.specific_force_weight",
        ),
        ("iterations = 0", "mpc.iterations"),
        (
            "tilt_rate_max_deg_s = [0.0, 3.0]",
            "mpc.tilt_rate_max_deg_s",
        ),
        (
            "tilt_rate_max_deg_s = [3.0, nan]",
            "mpc.tilt_rate_max_deg_s",
        ),
        ("tilt_rate_max_deg_s = [3.0]", "tilt_rate_max_deg_s"),
        ("rotation_pass_hz = -0.5", "mpc.rotation_pass_hz"),
        ("rotation_pass_hz = nan", "mpc.rotation_pass_hz"),
        ("rotation_pass_hz = 25.0", "mpc.rotation_pass_hz"),
        (
            "reference_decay_s = [inf, 0.0, inf, inf, inf, inf]",
            "mpc.reference_decay_s",
        ),
        (
            "reference_decay_s = [inf, -2.0, inf, inf, inf, inf]",
            "mpc.reference_decay_s",
        ),
        (
            "reference_decay_s = [nan, 2.0, inf, inf, inf, inf]",
            "mpc.reference_decay_s",
        ),
        ("reference_decay_s = 2.0", "reference_decay_s"),
        ("step_growth = 0.9", "mpc.step_growth"),
        ("step_growth = nan", "mpc.step_growth"),
        (
            "horizon_s = 0.4\nstep_s = 0.2\nstep_growth = 3.0",
            "mpc.horizon_s",
        ),
        (
            "step_s = 0.01\nstep_growth = 1.5\nrate_hz = 50.0",
            "mpc.rate_hz",
        ),
    ] {
        let text = format!("{base}\n[mpc]\n{table}\n");
        match Machine::from_toml_str(&text) {
            Err(Error::InvalidDescription { reason, .. }) => {
                assert!(reason.contains(key), "{table}: {reason}");
            }
            other => panic!("{table}: {other:?}"),
        }
    }
}

fn reachable_and_level(run: &CueRun, j: &Judgement, machine: &Machine) {
    assert_eq!(j.unreachable, 0);
    assert!(
        run.points
            .iter()
            .all(|p| is_reachable(&machine.platform, &p.pose))
    );
    assert!(
        j.peak_tilt <= machine.cueing.tilt_max + 1e-9,
        "{}",
        j.peak_tilt.to_degrees()
    );
    let stats = run.mpc.as_ref().unwrap();
    assert_eq!(stats.failed, 0);
    assert!(stats.fell_back_at.is_none());
}

#[test]
fn on_cornering_the_mpc_feels_closer_than_the_washout_within_the_limits() {
    let machine = Machine::paper_optimum();
    let (_, washout) = cued("cornering", false, false);
    let (run, mpc) = cued("cornering", true, false);
    reachable_and_level(&run, &mpc, &machine);
    assert!(
        mpc.specific_force.rms <= washout.specific_force.rms,
        "{} > {}",
        mpc.specific_force.rms,
        washout.specific_force.rms
    );
    assert!(mpc.angular_velocity.rms <= washout.angular_velocity.rms);
    // It uses the travel the washout leaves: some carriage near its end.
    assert!(
        mpc.travel_used.iter().any(|v| *v > 0.9),
        "{:?}",
        mpc.travel_used
    );
    // The limiter did not have to act.
    let limited = limited_ticks(&run);
    assert_eq!(limited, 0);
    // Knowing the future helps.
    let (run, preview) = cued("cornering", true, true);
    reachable_and_level(&run, &preview, &machine);
    assert!(preview.specific_force.rms < mpc.specific_force.rms);
}

#[test]
fn on_braking_the_mpc_feels_more_of_the_stop_within_the_limits() {
    let machine = Machine::paper_optimum();
    let (_, washout) = cued("braking", false, false);
    let (run, mpc) = cued("braking", true, false);
    reachable_and_level(&run, &mpc, &machine);
    assert!(mpc.specific_force.rms < washout.specific_force.rms);
}

/// The perceived errors of the washout, of the predictive cueing in real time and previewed,
/// on one scenario.
fn three_ways(machine: &Machine, name: &str) -> [Judgement; 3] {
    [(false, false), (true, false), (true, true)].map(|(mpc, preview)| {
        let (run, j) = cued_on(machine, name, mpc, preview);
        if mpc {
            reachable_and_level(&run, &j, machine);
        }
        j
    })
}

/// A lane change (0.4 g one way for 1.5 s, then the other, the yaw rate of 20 m/s) or a
/// slalom (0.3 g at 0.5 Hz for 10 s, the same yaw): vehicle samples at 100 Hz.
fn lateral(name: &str) -> Vec<(f64, [f64; 3], [f64; 3])> {
    let smooth = |t: f64, start: f64, end: f64, rise: f64| {
        let s = ((t - start) / rise).min((end - t) / rise).clamp(0.0, 1.0);
        s * s * (3.0 - 2.0 * s)
    };
    let (seconds, lateral): (f64, Box<dyn Fn(f64) -> f64>) = match name {
        "lane change" => (
            8.0,
            Box::new(move |t| 0.4 * G * (smooth(t, 1.0, 2.5, 0.3) - smooth(t, 2.5, 4.0, 0.3))),
        ),
        _ => (
            12.0,
            Box::new(|t: f64| {
                if (1.0..11.0).contains(&t) {
                    0.3 * G * (std::f64::consts::PI * (t - 1.0)).sin()
                } else {
                    0.0
                }
            }),
        ),
    };
    (0..(seconds * 100.0) as usize)
        .map(|k| {
            let t = k as f64 / 100.0;
            let fy = lateral(t);
            (t, [0.0, fy, G], [0.0, 0.0, (fy / 20.0).to_degrees()])
        })
        .collect()
}

#[test]
fn on_every_built_in_scenario_and_lateral_manoeuvres_the_mpc_feels_closer_than_the_washout() {
    // What the rider perceives of the set-points alone, against the washout's: in real time
    // every force error no larger, previewed smaller still; the rotation's error no larger,
    // either way; every set-point reachable, the tilt within its limit, no solve failed.
    // (The geometric means of the force's ratios, 0.95 in real time and 0.81 previewed, are
    // above the 0.9 and 0.8 asked for: BENCHMARKS.md.)
    let machine = Machine::paper_optimum();
    let check = |name: &str, [washout, mpc, preview]: [Judgement; 3]| {
        let force = washout.specific_force.rms;
        let rotation = washout.angular_velocity.rms;
        assert!(
            mpc.specific_force.rms <= force,
            "{name}: {} > {force}",
            mpc.specific_force.rms
        );
        for (run, j) in [("real time", &mpc), ("previewed", &preview)] {
            assert!(
                j.angular_velocity.rms <= rotation,
                "{name} {run}: {} > {} °/s",
                j.angular_velocity.rms.to_degrees(),
                rotation.to_degrees()
            );
        }
        assert!(
            preview.specific_force.rms < mpc.specific_force.rms,
            "{name}: knowing the future does not help"
        );
    };
    for name in ["braking", "accelerating", "cornering", "drive"] {
        check(name, three_ways(&machine, name));
    }
    // Other drives: a lane change and a slalom, where a fast held-cue roll would be felt.
    for name in ["lane change", "slalom"] {
        let samples = lateral(name);
        let runs = [(false, false), (true, false), (true, true)].map(|(mpc, preview)| {
            let (run, j) = cued_samples(&machine, &samples, mpc, preview);
            if mpc {
                reachable_and_level(&run, &j, &machine);
            }
            j
        });
        check(name, runs);
    }
}

/// The largest pitch rate of the set-points after `from` s, rad/s (central differences).
fn largest_pitch_rate(run: &CueRun, from: f64) -> f64 {
    run.points
        .windows(3)
        .filter(|w| w[1].t >= from)
        .map(|w| ((w[2].pose.pitch - w[0].pose.pitch) / (w[2].t - w[0].t)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_tilt_rate_beyond_the_vehicles_own_is_bounded() {
    // A hard stop: the vehicle does not pitch, so the platform's pitch rate is all tilt, at
    // most the bound (3 °/s by default, the washout's); without the bound it tilts faster.
    let mut machine = Machine::paper_optimum();
    let bound = machine.mpc.tilt_rate_max[1].unwrap();
    assert!((bound - 3f64.to_radians()).abs() < 1e-12);
    let (run, _) = cued_on(&machine, "braking", true, false);
    let fastest = largest_pitch_rate(&run, 2.0);
    assert!(
        fastest <= bound * 1.001,
        "{} > {} °/s",
        fastest.to_degrees(),
        bound.to_degrees()
    );
    machine.mpc.tilt_rate_max = [None, None];
    let (run, _) = cued_on(&machine, "braking", true, false);
    assert!(largest_pitch_rate(&run, 2.0) > 2.0 * bound);
    // A vehicle pitching at 10 °/s for half a second (then back) with no force: the platform
    // may follow its rotation beyond the bound (with the pitch rate's error weighed heavily
    // and the pitch free to leave home), but never by more than the bound beyond it.
    let mut machine = Machine::paper_optimum();
    machine.mpc.angular_velocity_weight[1] = 10.0 / 1f64.to_radians().powi(2);
    machine.mpc.home_weight[4] = 1.0;
    let samples: Vec<_> = (0..600)
        .map(|k| {
            let t = k as f64 / 100.0;
            let wy = if (3.0..3.5).contains(&t) {
                10.0
            } else if (4.0..4.5).contains(&t) {
                -10.0
            } else {
                0.0
            };
            (t, [0.0, 0.0, G], [0.0, wy, 0.0])
        })
        .collect();
    let o = options(&machine, Some(Solving::Inline));
    let run = cue_run(&machine, &samples, &o, false).unwrap();
    let fastest = largest_pitch_rate(&run, 2.0);
    assert!(
        fastest > bound * 1.2 && fastest <= 13f64.to_radians() * 1.001,
        "{} °/s",
        fastest.to_degrees()
    );
}

#[test]
fn the_tick_follows_each_plan_from_its_own_start_so_the_cue_is_the_integral_of_its_rates() {
    // A plan asked for at t starts at t + 1/rate from the state the plan followed predicts
    // there: handed over at that time, the pose continues with its rate (and the position
    // steps are the trapezoid of the rates, exact for held accelerations). Handed over at
    // once, the pose would jump ahead by a solve period's motion and stand still there.
    for growth in [1.25, 1.0] {
        let mut machine = Machine::paper_optimum();
        machine.mpc.step_growth = growth;
        follows_its_rates(&machine);
    }
}

/// The predictive cueing of `machine` on a hard stop, tick by tick: each position step the
/// trapezoid of the rates.
fn follows_its_rates(machine: &Machine) {
    let o = options(machine, Some(Solving::Inline));
    let mpc = o.mpc.unwrap();
    let config = o.planner_config(&machine.platform, &mpc);
    let mut cueing = MpcCueing::new(
        &machine.platform,
        config,
        o.cueing,
        o.period,
        Solving::Inline,
    )
    .unwrap();
    cueing.reset(0.0);
    let dt = o.period;
    let mut previous: Option<Cue> = None;
    let (mut worst, mut moved) = (0.0f64, 0.0f64);
    for k in 0..2000 {
        let t = k as f64 * dt;
        // Half a second at rest, then a hard stop held.
        let f = if t < 0.5 {
            [0.0, 0.0, G]
        } else {
            [-0.8 * G, 0.0, G]
        };
        let cue = cueing.step(t, f, [0.0; 3]);
        if let Some(p) = previous {
            let (a, b) = (p.pose.to_array(), cue.pose.to_array());
            for i in 0..6 {
                let step = b[i] - a[i];
                let trapezoid = 0.5 * (p.rates[i] + cue.rates[i]) * dt;
                worst = worst.max((step - trapezoid).abs());
                moved = moved.max(step.abs());
            }
        }
        previous = Some(cue);
    }
    assert_eq!(cueing.stats().failed, 0);
    assert!(moved > 1e-5, "the platform moved at most {moved} a tick");
    assert!(worst < 1e-9, "a position step off its rates by {worst}");
}

#[test]
fn solves_that_cannot_keep_up_fall_back_to_the_washout_within_the_limits() {
    // Ticks far faster than real time: the solver's thread is always behind, every due solve
    // is late, and after ten the cueing is the washout's; no set-point leaves the limits.
    let machine = Machine::paper_optimum();
    let samples = scenario("braking").unwrap();
    let o = options(&machine, Some(Solving::Thread));
    let run = cue_run(&machine, &samples, &o, false).unwrap();
    let stats = run.mpc.as_ref().unwrap();
    assert!(stats.late >= 10, "{stats:?}");
    assert!(stats.fell_back_at.is_some());
    assert!(
        run.points
            .iter()
            .all(|p| is_reachable(&machine.platform, &p.pose))
    );
    // The washout's cue took over: the platform still pitches for the stop.
    assert!(
        run.points
            .iter()
            .any(|p| p.pose.pitch.abs() > 2f64.to_radians())
    );
}

/// Not a check: prints the comparison for `[mpc]` values in the environment
/// (`MPC_HORIZON`, `MPC_STEP`, `MPC_GROWTH`, `MPC_W` per (°/s)²: one or `x,y,z`,
/// `MPC_HOME` and `MPC_INPUT`: one or six, `MPC_F`: three,
/// `MPC_TILT_RATE`: roll's and pitch's in °/s, `MPC_PASS`: `rotation_pass_hz`,
/// `MPC_DECAY`: `reference_decay_s`,
/// `MPC_SCENARIOS`, and
/// `MPC_RUNS` of `washout,mpc,preview`), for tuning by hand.
#[test]
#[ignore = "prints a comparison for tuning; run with --ignored --nocapture"]
fn compare() {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let scenarios = std::env::var("MPC_SCENARIOS").unwrap_or_else(|_| "braking,cornering".into());
    for name in scenarios.split(',') {
        let mut machine = Machine::paper_optimum();
        if let Some(v) = env("MPC_HORIZON") {
            machine.mpc.horizon = v;
        }
        if let Some(v) = env("MPC_STEP") {
            machine.mpc.step = v;
        }
        if let Some(v) = env("MPC_GROWTH") {
            machine.mpc.step_growth = v;
        }
        // A comma-separated list of numbers.
        let list = |k: &str| -> Option<Vec<f64>> {
            let text = std::env::var(k).ok()?;
            Some(text.split(',').filter_map(|v| v.parse().ok()).collect())
        };
        // One weight for all three axes, or three (x,y,z), per (°/s)².
        if let Some(w) = list("MPC_W") {
            let w = if let [x, y, z] = w[..] {
                [x, y, z]
            } else {
                [w[0]; 3]
            };
            machine.mpc.angular_velocity_weight = w.map(|v| v / 1f64.to_radians().powi(2));
        }
        // Six weights (surge, sway, heave, roll, pitch, yaw), or one for all six.
        let six = |k: &str| -> Option<[f64; 6]> {
            match list(k)?[..] {
                [a, b, c, d, e, f] => Some([a, b, c, d, e, f]),
                [w] => Some([w; 6]),
                _ => None,
            }
        };
        if let Some(w) = six("MPC_HOME") {
            machine.mpc.home_weight = w;
        }
        if let Some(w) = six("MPC_INPUT") {
            machine.mpc.input_weight = w;
        }
        if let Some([x, y, z]) = list("MPC_F").and_then(|w| <[f64; 3]>::try_from(w).ok()) {
            machine.mpc.specific_force_weight = [x, y, z];
        }
        // Roll's and pitch's tilt rate, °/s (`inf`: no bound).
        if let Some([roll, pitch]) =
            list("MPC_TILT_RATE").and_then(|r| <[f64; 2]>::try_from(r).ok())
        {
            machine.mpc.tilt_rate_max =
                [roll, pitch].map(|v| v.is_finite().then(|| v.to_radians()));
        }
        if let Some(v) = env("MPC_PASS") {
            machine.mpc.rotation_pass_hz = v;
        }
        if let Some(v) = six("MPC_DECAY") {
            machine.mpc.reference_decay = v;
        }
        // A built-in scenario, a rough road (`rocking`), or a lateral drive (`lane`, `slalom`).
        let samples = match name {
            "rocking" => rocking(2.0, 2f64.to_radians()),
            "lane" => lateral("lane change"),
            "slalom" => lateral("slalom"),
            _ => scenario(name).unwrap(),
        };
        let runs = std::env::var("MPC_RUNS").unwrap_or_else(|_| "washout,mpc,preview".into());
        let runs = [
            ("washout", false, false),
            ("mpc", true, false),
            ("preview", true, true),
        ]
        .into_iter()
        .filter(|(run, ..)| runs.split(',').any(|r| r == *run))
        .map(|(_, mpc, preview)| (mpc, preview));
        for (mpc, preview) in runs {
            let started = std::time::Instant::now();
            let (run, j) = cued_samples(&machine, &samples, mpc, preview);
            let seconds = started.elapsed().as_secs_f64();
            let s = run.mpc.clone().unwrap_or_default();
            eprintln!(
                "{name} mpc={mpc} preview={preview}: f {:.3} m/s², w {:.3} °/s, tilt {:.2}°, unreachable {}, {seconds:.1} s, median {:.1} ms, failed {}, surge {:.0} to {:.0} mm",
                j.specific_force.rms,
                j.angular_velocity.rms.to_degrees(),
                j.peak_tilt.to_degrees(),
                j.unreachable,
                s.quantile(0.5) * 1e3,
                s.failed,
                run.points
                    .iter()
                    .map(|p| p.pose.x)
                    .fold(f64::INFINITY, f64::min)
                    * 1e3,
                run.points
                    .iter()
                    .map(|p| p.pose.x)
                    .fold(f64::NEG_INFINITY, f64::max)
                    * 1e3,
            );
            // `MPC_TRACE`: the surge every half second, mm (the set-points at 1 kHz).
            if std::env::var("MPC_TRACE").is_ok() {
                let trace: Vec<String> = run
                    .points
                    .iter()
                    .step_by(500)
                    .map(|p| format!("{:.0}", p.pose.x * 1e3))
                    .collect();
                eprintln!("  surge every 0.5 s: {}", trace.join(" "));
            }
        }
    }
}

/// A vehicle rolling and pitching `amplitude` at `hz` (a rough road) from 2 s to 10 s, and
/// still for 2 s after, about a point `h` below the rider's head (the default head's height
/// above `{P}`, as a car rolls about a centre below its driver): in the head's frame gravity
/// turned, `g (-sin θ, sin φ, cos φ cos θ)`, the head's swing, tangential `(h θ̈, -h φ̈)` and
/// centripetal `-h (φ̇² + θ̇²)` (small angles), and the rates (°/s, as vehicle samples have
/// them).
fn rocking(hz: f64, amplitude: f64) -> Vec<(f64, [f64; 3], [f64; 3])> {
    let w = std::f64::consts::TAU * hz;
    let h = PerceptionParams::default().head.z;
    (0..=1200)
        .map(|k| {
            let t = k as f64 / 100.0;
            if !(2.0..10.0).contains(&t) {
                return (t, [0.0, 0.0, G], [0.0; 3]);
            }
            let s = w * (t - 2.0);
            // Roll, then pitch a radian of phase later: angle, rate, acceleration.
            let motion = |phase: f64| {
                (
                    amplitude * (s + phase).sin(),
                    amplitude * w * (s + phase).cos(),
                    -amplitude * w * w * (s + phase).sin(),
                )
            };
            let ((phi, dphi, ddphi), (theta, dtheta, ddtheta)) = (motion(0.0), motion(1.0));
            (
                t,
                [
                    -G * theta.sin() + h * ddtheta,
                    G * phi.sin() - h * ddphi,
                    G * phi.cos() * theta.cos() - h * (dphi * dphi + dtheta * dtheta),
                ],
                [dphi.to_degrees(), dtheta.to_degrees(), 0.0],
            )
        })
        .collect()
}

#[test]
fn a_vehicle_rocking_fast_is_followed_by_the_passed_rotation() {
    // 2 Hz, 2°: the plans alone (steps of 0.2 s and more) leave the rotation unfelt; passed
    // beside them it is felt nearly as the driver feels it, and better than the washout's.
    let samples = rocking(2.0, 2f64.to_radians());
    let machine = Machine::paper_optimum();
    assert_eq!(machine.mpc.rotation_pass_hz, 0.5);
    let (run, passed) = cued_samples(&machine, &samples, true, false);
    let mut without = machine.clone();
    without.mpc.rotation_pass_hz = 0.0;
    let (_, alone) = cued_samples(&without, &samples, true, false);
    let (_, washout) = cued_samples(&machine, &samples, false, false);
    let w = |j: &Judgement| j.angular_velocity.rms.to_degrees();
    assert!(
        w(&passed) < 0.4 * w(&alone) && w(&passed) < w(&washout),
        "passed {} °/s, plans alone {}, washout {}",
        w(&passed),
        w(&alone),
        w(&washout)
    );
    // The force too is felt closer than by the plans alone (the tilt's gravity and the head's
    // swing given with the rotation); the washout's, whose plain high-pass has no plan
    // beside it chasing each sample held, is closer still on this drive (0.51 against 0.75
    // m/s²), and previewed the plan's is (0.41).
    assert!(
        passed.specific_force.rms < 0.6 * alone.specific_force.rms,
        "{} m/s² passed, {} the plans alone",
        passed.specific_force.rms,
        alone.specific_force.rms
    );
    let (_, previewed) = cued_samples(&machine, &samples, true, true);
    assert!(
        previewed.specific_force.rms < washout.specific_force.rms && w(&previewed) < w(&washout),
        "previewed {} m/s², {} °/s; washout {}, {}",
        previewed.specific_force.rms,
        w(&previewed),
        washout.specific_force.rms,
        w(&washout)
    );
    assert_eq!(passed.unreachable, 0);
    assert!(passed.peak_tilt <= machine.cueing.tilt_max + 1e-9);
    let stats = run.mpc.as_ref().unwrap();
    assert_eq!((stats.failed, stats.late, stats.fell_back_at), (0, 0, None));
    let limited = limited_ticks(&run);
    assert_eq!(limited, 0, "the limiter acted");
}

/// In real time, a lateral force the plan expects to die away in a tenth of a second is
/// hardly cued by tilt; decaying a channel the vehicle does not use changes nothing; and the
/// previewed run, which has the recorded future, is not decayed.
#[test]
fn a_decaying_reference_is_a_turn_the_plan_expects_to_end() {
    let mut held = Machine::paper_optimum();
    held.mpc.reference_decay = [f64::INFINITY; 6];
    let mut brief = held.clone();
    brief.mpc.reference_decay[1] = 0.1;
    let mut longitudinal = held.clone();
    longitudinal.mpc.reference_decay[0] = 0.1;
    let peak_roll = |run: &CueRun| {
        run.points
            .iter()
            .map(|p| p.pose.roll.abs())
            .fold(0.0, f64::max)
    };
    let (held_run, held_felt) = cued_on(&held, "cornering", true, false);
    let (brief_run, brief_felt) = cued_on(&brief, "cornering", true, false);
    assert!(
        peak_roll(&brief_run) < 0.5 * peak_roll(&held_run),
        "roll {:.2}° against {:.2}° held",
        peak_roll(&brief_run).to_degrees(),
        peak_roll(&held_run).to_degrees()
    );
    assert!(brief_felt.specific_force.rms > held_felt.specific_force.rms);
    // Cornering has no longitudinal force: its decay is of nothing.
    let (_, longitudinal_felt) = cued_on(&longitudinal, "cornering", true, false);
    assert_eq!(
        longitudinal_felt.specific_force.rms,
        held_felt.specific_force.rms
    );
    // Previewed, the decay is not applied.
    let (_, held_previewed) = cued_on(&held, "cornering", true, true);
    let (_, brief_previewed) = cued_on(&brief, "cornering", true, true);
    assert_eq!(
        brief_previewed.specific_force.rms,
        held_previewed.specific_force.rms
    );
    assert_eq!(
        brief_previewed.angular_velocity.rms,
        held_previewed.angular_velocity.rms
    );
}
