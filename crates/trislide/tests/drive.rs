//! The set-point generator under any input: every set-point reachable and within the
//! actuators' speed and acceleration limits; engage, park and the watchdog ramp smoothly.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;

use common::check_set_points as check;
use proptest::prelude::*;
use trislide::drive::{DriveOptions, Driver, Input, status};
use trislide::dynamics::ActuatorRatings;
use trislide::{Platform, Pose};

fn options() -> DriveOptions {
    DriveOptions::with_ratings(ActuatorRatings::default())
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
    assert_parked_at_home(&points);
    // The park is slow: no actuator near its speed limit.
    let fastest = points[5000..]
        .iter()
        .flat_map(|p| p.rates.to_array())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(fastest < 0.5 * o.limits(3)[0], "{fastest}");
}

/// The last set-point is parked, at home.
fn assert_parked_at_home(points: &[trislide::drive::SetPoint]) {
    let last = points.last().unwrap();
    assert!(
        last.status & status::PARKED != 0,
        "{}",
        status::describe(last.status)
    );
    assert!(last.pose.to_array().iter().all(|v| v.abs() < 1e-9));
}

/// The largest jerk of the joint set-points (m/s³) over `points`.
fn largest_joint_jerk(points: &[trislide::drive::SetPoint], period: f64) -> f64 {
    common::largest_joint_acceleration_and_jerk(points, period).1
}

/// How a park begins in [`a_park_from_motion_is_limited_in_jerk`].
#[derive(Debug, Clone, Copy)]
enum Source {
    /// A profile's references (surge and roll sines), parked on command.
    Profile,
    /// Vehicle motion through the washout (braking and a slalom), parked by the watchdog.
    Washout,
    /// Vehicle motion through the predictive cueing, parked on command.
    Predictive,
}

/// A park that begins while the platform moves takes over its rate and acceleration: the
/// joints' jerk where it begins is of the order of the motion's own (a park from the
/// command at rest braked in one tick: 4 000 to 16 000 m/s³ here), and over the park too;
/// the machine still ends at home at rest within the ramp, and the park keeps within the
/// workspace (its rate brought to zero faster where the whole ramp would leave it).
#[test]
fn a_park_from_motion_is_limited_in_jerk() {
    let machine = Platform::paper_optimum();
    // Park at 3.14 s: surge at its fastest, roll accelerating; the vehicle mid-slalom.
    let last_input = 3140;
    for source in [Source::Profile, Source::Washout, Source::Predictive] {
        let mut o = options();
        if let Source::Predictive = source {
            let m = trislide::Machine::paper_optimum();
            o.mpc = Some(trislide::drive::mpc::MpcOptions {
                params: m.mpc,
                perception: m.perception,
                solving: trislide::drive::mpc::Solving::Inline,
            });
        }
        let input = |t: f64| match source {
            Source::Profile => Input::Motion {
                pose: Pose::new(
                    0.06 * (3.0 * t).sin(),
                    0.0,
                    0.0,
                    0.05 * (4.0 * t).sin(),
                    0.0,
                    0.0,
                ),
                turntable: [0.0; 2],
            },
            Source::Washout | Source::Predictive => Input::Vehicle {
                specific_force: [-4.0, 3.0 * (2.0 * t).sin(), -9.80665],
                angular_velocity: [0.0, 0.0, 0.3 * (2.0 * t).cos()],
            },
        };
        let watchdog = matches!(source, Source::Washout);
        let mut driver = Driver::new(&machine, o).unwrap();
        let mut points = Vec::new();
        for k in 0..last_input + 3000 {
            let t = k as f64 * o.period;
            let given = match k.cmp(&last_input) {
                std::cmp::Ordering::Less => Some(input(t)),
                std::cmp::Ordering::Equal if !watchdog => Some(Input::Park),
                _ => None,
            };
            points.push(driver.tick(t, given));
        }
        check(&machine, &o, &points).unwrap();
        let start = points
            .iter()
            .position(|p| p.status & status::PARKING != 0)
            .unwrap();
        let moving = &points[start - 1];
        let fastest = moving
            .rates
            .to_array()
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            moving.status & status::ENGAGED != 0 && fastest > 0.05,
            "{source:?}: {fastest}"
        );
        let during = largest_joint_jerk(&points[2500..start], o.period);
        let onset = largest_joint_jerk(&points[start - 3..start + 300], o.period);
        let park = largest_joint_jerk(&points[start..], o.period);
        // The washout's command is chased by the joints (not fed forward), as it was engaged.
        let bound = match source {
            Source::Washout => 2.0 * during,
            Source::Profile | Source::Predictive => 50.0,
        };
        assert!(
            onset < 50.0 && park < bound,
            "{source:?}: jerk {during:.1} m/s³ engaged, {onset:.1} where the park begins, \
             {park:.1} over the park"
        );
        let limited = points[start..]
            .iter()
            .filter(|p| p.status & status::WORKSPACE_LIMIT != 0)
            .count();
        assert_eq!(limited, 0, "{source:?}: the park's path left the workspace");
        assert_parked_at_home(&points);
        let parked_at = points[start..]
            .iter()
            .position(|p| p.status & status::PARKED != 0);
        assert!(
            parked_at.unwrap() <= (o.ramp / o.period) as usize + 5,
            "{source:?}"
        );
    }
}
