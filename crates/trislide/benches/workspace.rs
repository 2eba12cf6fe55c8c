//! Workspace speed on the default machine.
//!
//! Issue targets: the single-axis ranges (12 searches) at most 200 µs; the constant-orientation
//! workspace at 5 mm resolution at most 1 s on the two cores.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use trislide::Platform;
use trislide::workspace::{constant_orientation_workspace, single_axis_ranges};

fn bench_workspace(c: &mut Criterion) {
    let machine = Platform::paper_optimum();
    c.bench_function("workspace/single_axis_ranges_12_searches", |b| {
        b.iter(|| black_box(single_axis_ranges(black_box(&machine))));
    });
    let mut group = c.benchmark_group("workspace");
    group.sample_size(20);
    group.bench_function("constant_orientation_5mm", |b| {
        b.iter(|| {
            black_box(constant_orientation_workspace(
                &machine,
                [0.0; 3],
                0.005,
                &|_| {},
            ))
        });
    });
    group.finish();
}

criterion_group!(benches, bench_workspace);
criterion_main!(benches);
