//! The set-point generator under any input: every set-point reachable and within the
//! actuators' speed and acceleration limits; engage, park and the watchdog ramp smoothly.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use proptest::prelude::*;
use trislide::drive::{DriveOptions, Driver, Input, SetPoint, status};
use trislide::dynamics::ActuatorRatings;
use trislide::{Platform, Pose, is_reachable};

fn options() -> DriveOptions {
    DriveOptions::with_ratings(ActuatorRatings::default())
}

/// Checks every set-point of a run: reachable, joints in range, speeds and accelerations
/// within the limits, speeds consistent with the positions.
fn check(machine: &Platform, o: &DriveOptions, points: &[SetPoint]) -> Result<(), String> {
    let [l_min, l_max] = machine.leg_length_range();
    let mut previous: Option<&SetPoint> = None;
    for p in points {
        let q = p.joints.to_array();
        let v = p.rates.to_array();
        if !is_reachable(machine, &p.pose) {
            return Err(format!("t {}: unreachable {:?}", p.t, p.pose));
        }
        for k in 0..6 {
            let (lo, hi) = if k < 3 {
                (0.0, machine.slideways()[k].length)
            } else {
                (l_min, l_max)
            };
            if q[k] < lo - 1e-12 || q[k] > hi + 1e-12 {
                return Err(format!(
                    "t {}: joint {k} at {} outside [{lo}, {hi}]",
                    p.t, q[k]
                ));
            }
            let [v_max, a_max] = o.limits(k);
            if v[k].abs() > v_max * (1.0 + 1e-9) {
                return Err(format!("t {}: joint {k} speed {} > {v_max}", p.t, v[k]));
            }
            if let Some(prev) = previous {
                let a = (v[k] - prev.rates.to_array()[k]) / o.period;
                if a.abs() > a_max * (1.0 + 1e-6) {
                    return Err(format!("t {}: joint {k} acceleration {a} > {a_max}", p.t));
                }
                let moved = (q[k] - prev.joints.to_array()[k]) / o.period;
                if (moved - v[k]).abs() > 1e-6 * v_max {
                    return Err(format!(
                        "t {}: joint {k} moved at {moved}, reported {}",
                        p.t, v[k]
                    ));
                }
            }
        }
        // The command's pitch is clamped at 80°; the joints' path may pass it by a little, but
        // never comes near the Euler-angle singularity at 90°.
        if p.pose.pitch.abs() > 85f64.to_radians() {
            return Err(format!("t {}: pitch {}", p.t, p.pose.pitch));
        }
        previous = Some(p);
    }
    Ok(())
}

/// One tick's input in an adversarial stream.
#[derive(Debug, Clone)]
enum Event {
    Silence,
    Vehicle([f64; 6]),
    Pose([f64; 6]),
    Park,
}

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -20.0..20.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e300),
        1 => Just(1e6),
        2 => Just(0.0),
    ]
}

fn event() -> impl Strategy<Value = Event> {
    prop_oneof![
        3 => Just(Event::Silence),
        4 => prop::array::uniform6(value()).prop_map(Event::Vehicle),
        3 => prop::array::uniform6(value()).prop_map(|v| Event::Pose(v.map(|x| x * 0.05))),
        1 => Just(Event::Park),
    ]
}

/// A stream: bursts of one event held for a number of ticks.
fn stream() -> impl Strategy<Value = Vec<(Event, usize)>> {
    prop::collection::vec((event(), 1usize..400), 1..25)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    #[test]
    fn every_set_point_is_reachable_and_within_limits(stream in stream()) {
        let machine = Platform::paper_optimum();
        let o = options();
        let mut driver = Driver::new(&machine, o).unwrap();
        let mut points = Vec::new();
        let mut k = 0usize;
        for (event, ticks) in &stream {
            for _ in 0..*ticks {
                let input = match event {
                    Event::Silence => None,
                    Event::Vehicle(v) => Some(Input::Vehicle {
                        specific_force: [v[0], v[1], v[2] + 9.81],
                        angular_velocity: [v[3], v[4], v[5]],
                    }),
                    Event::Pose(v) => Some(Input::Pose(Pose::from_array(*v))),
                    Event::Park => Some(Input::Park),
                };
                points.push(driver.tick(k as f64 * o.period, input));
                k += 1;
            }
        }
        // And silence at the end: the watchdog parks the machine at home.
        for _ in 0..4000 {
            points.push(driver.tick(k as f64 * o.period, None));
            k += 1;
        }
        prop_assert!(check(&machine, &o, &points).is_ok(), "{:?}", check(&machine, &o, &points));
        let last = points.last().unwrap();
        prop_assert!(last.status & status::PARKED != 0, "{}", status::describe(last.status));
        prop_assert!(last.pose.to_array().iter().all(|v| v.abs() < 1e-9));
    }
}

/// A pose far outside the workspace is brought back to the boundary along its own
/// direction: +500 mm of surge ends at the surge limit, 155.885 mm.
#[test]
fn out_of_workspace_commands_stop_at_the_boundary_along_their_direction() {
    let machine = Platform::paper_optimum();
    let o = options();
    let mut driver = Driver::new(&machine, o).unwrap();
    let far = Pose::new(0.5, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut last = None;
    for k in 0..6000 {
        last = Some(driver.tick(k as f64 * o.period, Some(Input::Pose(far))));
    }
    let last = last.unwrap();
    assert!(last.status & status::WORKSPACE_LIMIT != 0);
    assert!(
        (last.pose.x - 135.0 / 30f64.to_radians().cos() * 1e-3).abs() < 1e-6,
        "{:?}",
        last.pose
    );
    assert!(last.pose.y.abs() < 1e-9 && last.pose.z.abs() < 1e-9);
    // A 90° pitch command never reaches the output.
    let mut driver = Driver::new(&machine, o).unwrap();
    for k in 0..6000 {
        let p = driver.tick(
            k as f64 * o.period,
            Some(Input::Pose(Pose::new(
                0.0,
                0.0,
                0.0,
                0.0,
                std::f64::consts::FRAC_PI_2,
                0.0,
            ))),
        );
        assert!(p.pose.pitch.abs() <= o.pitch_limit + 1e-9);
    }
}

/// Engage ramps from home, the watchdog parks smoothly when the input stops, and the machine
/// ends at home at rest; the statuses say so in that order.
#[test]
fn engage_watchdog_and_park() {
    let machine = Platform::paper_optimum();
    let o = options();
    let mut driver = Driver::new(&machine, o).unwrap();
    let target = Pose::new(0.05, -0.03, 0.04, 0.05, -0.04, 0.1);
    let mut points = Vec::new();
    for k in 0..10_000 {
        let input = (k < 5000).then_some(Input::Pose(target));
        points.push(driver.tick(k as f64 * o.period, input));
    }
    check(&machine, &o, &points).unwrap();
    assert!(points[10].status & status::ENGAGING != 0);
    let engaged = &points[4000];
    assert!(
        engaged.status & status::ENGAGED != 0,
        "{}",
        status::describe(engaged.status)
    );
    for k in 0..6 {
        assert!((engaged.pose.to_array()[k] - target.to_array()[k]).abs() < 1e-9);
    }
    let after = &points[5000 + (o.watchdog / o.period) as usize + 5];
    assert!(
        after.status & status::WATCHDOG != 0 && after.status & status::PARKING != 0,
        "{}",
        status::describe(after.status)
    );
    let last = points.last().unwrap();
    assert!(
        last.status & status::PARKED != 0,
        "{}",
        status::describe(last.status)
    );
    assert!(last.pose.to_array().iter().all(|v| v.abs() < 1e-9));
    // The park is slow: no actuator near its speed limit.
    let fastest = points[5000..]
        .iter()
        .flat_map(|p| p.rates.to_array())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(fastest < 0.5 * o.limits(3)[0], "{fastest}");
}
