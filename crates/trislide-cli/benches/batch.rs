//! Batch IK from CSV to CSV over a million poses, against the same I/O without the
//! kinematics (seeded, in memory, so the disk does not enter the figure).
//!
//! Issue target: the batch in well under a second more than the I/O itself costs.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use trislide::Platform;
use trislide_cli::shared::batch::{OutputFormat, echo_poses, ik_batch};

const ROWS: usize = 1_000_000;

/// A million random poses (seed 7) as CSV text, with full-precision numbers.
fn poses_csv() -> Vec<u8> {
    let mut rng = StdRng::seed_from_u64(7);
    let mut text = String::from("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n");
    for _ in 0..ROWS {
        use std::fmt::Write;
        let _ = writeln!(
            text,
            "{},{},{},{},{},{}",
            rng.random_range(-150.0..150.0f64),
            rng.random_range(-130.0..130.0f64),
            rng.random_range(-100.0..100.0f64),
            rng.random_range(-20.0..20.0f64),
            rng.random_range(-20.0..20.0f64),
            rng.random_range(-30.0..30.0f64),
        );
    }
    text.into_bytes()
}

fn bench_batch(c: &mut Criterion) {
    let machine = Platform::paper_optimum();
    let input = poses_csv();
    let mut group = c.benchmark_group("batch_1M_poses");
    group.sample_size(10);
    group.measurement_time(std::time::Duration::from_secs(20));
    group.bench_function("io_only_parse_and_write", |b| {
        b.iter(|| {
            let mut out = Vec::with_capacity(input.len() * 2);
            let report = echo_poses(input.as_slice(), "bench", &mut out, &mut |_| {}).unwrap();
            assert_eq!(report.rows, ROWS);
            black_box(out.len())
        });
    });
    group.bench_function("ik_csv_to_csv", |b| {
        b.iter(|| {
            let mut out = Vec::with_capacity(input.len() * 2);
            let report = ik_batch(
                &machine,
                input.as_slice(),
                "bench",
                &mut out,
                OutputFormat::Csv,
                &mut |_| {},
            )
            .unwrap();
            assert_eq!(report.rows, ROWS);
            black_box(out.len())
        });
    });
    group.finish();
}

criterion_group!(benches, bench_batch);
criterion_main!(benches);
