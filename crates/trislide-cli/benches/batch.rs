//! Batch IK over 300 000 poses (seeded, about half of them unreachable), CSV to CSV and CSV to
//! JSON lines, against the same I/O without the kinematics (parse and re-format the poses) and
//! against the JSON lines' numbers formatted alone (their floor), from memory into a byte
//! counter, so the disk does not enter the figure. The peer outside Rust is
//! `benches/numpy_ik.py` (the same IK vectorised in numpy between `loadtxt` and `savetxt`),
//! timed on the same file by hand (see BENCHMARKS.md).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use trislide::Platform;
use trislide_cli::shared::batch::{OutputFormat, echo_poses, ik_batch};
use trislide_cli::shared::diagnostics::Diagnostics;

const ROWS: usize = 300_000;

/// Counts the bytes written and keeps none (so neither a disk nor a growing buffer enters the
/// figure).
#[derive(Default)]
struct Counter(usize);

impl std::io::Write for Counter {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.0 += bytes.len();
        Ok(bytes.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// 300 000 random poses (seed 7) as CSV text, with full-precision numbers.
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
    let mut group = c.benchmark_group("batch_300k_poses");
    group.sample_size(20);
    group.throughput(Throughput::Elements(ROWS as u64));
    group.bench_function("io_only_parse_and_write", |b| {
        b.iter(|| {
            let mut out = Vec::with_capacity(input.len() * 2);
            let report = echo_poses(
                input.as_slice(),
                "bench",
                &mut out,
                &mut Diagnostics::silent(),
            )
            .unwrap();
            assert_eq!(report.rows, ROWS);
            black_box(out.len())
        });
    });
    for (name, format) in [
        ("ik_csv_to_csv", OutputFormat::Csv),
        ("ik_csv_to_json_lines", OutputFormat::JsonLines),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut out = Counter::default();
                let report = ik_batch(
                    &machine,
                    input.as_slice(),
                    "bench",
                    &mut out,
                    format,
                    &mut Diagnostics::silent(),
                )
                .unwrap();
                assert_eq!(report.rows, ROWS);
                black_box(out.0)
            });
        });
    }
    // The floor of a JSON line: its shortest-round-trip numbers alone, each distinct one
    // formatted once by zmij on both cores as the batch does, nothing parsed, solved or
    // copied. The numbers are taken from the lines themselves (every number that is not an
    // integer), so they are the ones `ik_csv_to_json_lines` writes.
    let numbers = json_line_numbers(&machine, &input);
    group.bench_function("json_numbers_only", |b| {
        b.iter(|| {
            let bytes: usize = numbers
                .par_chunks(ROWS / 64)
                .map(|rows| {
                    let mut digits = zmij::Buffer::new();
                    rows.iter()
                        .flatten()
                        .map(|&v| digits.format_finite(v).len())
                        .sum::<usize>()
                })
                .sum();
            black_box(bytes)
        });
    });
    group.finish();
}

/// Each row's distinct non-integer numbers: the ones its JSON line holds.
fn json_line_numbers(machine: &Platform, input: &[u8]) -> Vec<Vec<f64>> {
    let mut lines = Vec::new();
    ik_batch(
        machine,
        input,
        "bench",
        &mut lines,
        OutputFormat::JsonLines,
        &mut Diagnostics::silent(),
    )
    .unwrap();
    fn collect(value: &serde_json::Value, numbers: &mut Vec<f64>) {
        match value {
            serde_json::Value::Number(n) if n.is_f64() => numbers.push(n.as_f64().unwrap()),
            serde_json::Value::Array(items) => items.iter().for_each(|v| collect(v, numbers)),
            serde_json::Value::Object(map) => map.values().for_each(|v| collect(v, numbers)),
            _ => {}
        }
    }
    let numbers: Vec<Vec<f64>> = lines
        .split(|&b| b == b'\n')
        .filter(|line| !line.is_empty())
        .map(|line| {
            let mut numbers = Vec::with_capacity(64);
            collect(&serde_json::from_slice(line).unwrap(), &mut numbers);
            // A value the line repeats (the joint values appear three times) is formatted
            // once.
            numbers.sort_by_key(|v| v.to_bits());
            numbers.dedup_by_key(|v| v.to_bits());
            numbers
        })
        .collect();
    assert_eq!(numbers.len(), ROWS);
    numbers
}

criterion_group!(benches, bench_batch);
criterion_main!(benches);
