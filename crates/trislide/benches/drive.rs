//! One tick of the real-time loop (cueing, limiter, IK, actuator limits, FK of the
//! set-point) on the default machine (seeded, reproducible).
//!
//! Issue target: at most 5 µs per tick.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use trislide::Platform;
use trislide::drive::{DriveOptions, Driver, Input};
use trislide::dynamics::ActuatorRatings;

fn bench_tick(c: &mut Criterion) {
    let machine = Platform::paper_optimum();
    let options = DriveOptions::with_ratings(ActuatorRatings::default());
    // A vehicle signal: slowly varying specific force and rates with noise (seed 5).
    let mut rng = StdRng::seed_from_u64(5);
    let inputs: Vec<Input> = (0..4000)
        .map(|k| {
            let t = f64::from(k) * 1e-3;
            let mut noise = || rng.random_range(-0.2..0.2);
            Input::Vehicle {
                specific_force: [
                    3.0 * (0.7 * t).sin() + noise(),
                    2.0 * (0.4 * t).sin() + noise(),
                    9.81 + noise(),
                ],
                angular_velocity: [0.1 * (1.3 * t).sin(), 0.05 * t.cos(), 0.2 * (0.3 * t).sin()],
            }
        })
        .collect();
    let mut group = c.benchmark_group("drive");
    group.throughput(Throughput::Elements(inputs.len() as u64));
    group.bench_function("tick_4000_engaged", |b| {
        // Engaged first (the ramp is 2 s), then timed.
        let mut driver = Driver::new(&machine, options).unwrap();
        let mut t = 0.0;
        for k in 0..3000 {
            driver.tick(t, Some(inputs[k % inputs.len()]));
            t += 1e-3;
        }
        b.iter(|| {
            for input in &inputs {
                black_box(driver.tick(t, Some(*input)));
                t += 1e-3;
            }
        });
    });
    group.finish();
}

criterion_group!(benches, bench_tick);
criterion_main!(benches);
