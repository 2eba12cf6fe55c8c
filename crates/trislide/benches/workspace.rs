//! Workspace speed on the default machine.
//!
//! Issue targets: the single-axis ranges (12 searches) at most 200 µs; one L9 round of the
//! paper's plan at most 5 ms; the constant-orientation workspace at 5 mm resolution at most
//! 1 s on the two cores.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use trislide::arrays::OrthogonalArray;
use trislide::design::{Factor, Plan, Response, run_experiment};
use trislide::workspace::{constant_orientation_workspace, single_axis_ranges};
use trislide::{Limits, Platform, SymmetricGeometry};

/// The paper's Table 3 on the L9 (as `plans/paper-table3.toml`).
fn paper_plan() -> Plan {
    let factor = |name: &str, key: &str, levels: [f64; 3], column| Factor {
        name: name.into(),
        key: key.into(),
        levels: levels.to_vec(),
        column,
    };
    Plan {
        array: OrthogonalArray::standard("L9").expect("L9"),
        factors: vec![
            factor("A", "platform_height_mm", [0.30, 0.35, 0.40], 0),
            factor("B", "base_height_mm", [1.00, 1.05, 1.10], 1),
            factor("C", "home_height_mm", [0.50, 0.55, 0.60], 2),
            factor("D", "leg_stroke_mm", [0.27, 0.30, 0.33], 3),
        ],
        weights: [1.0; 6],
        base: SymmetricGeometry::PAPER_OPTIMUM,
        limits: Limits::default(),
        response: Response::Eta,
    }
}

fn bench_workspace(c: &mut Criterion) {
    let machine = Platform::paper_optimum();
    c.bench_function("workspace/single_axis_ranges_12_searches", |b| {
        b.iter(|| black_box(single_axis_ranges(black_box(&machine))));
    });
    let plan = paper_plan();
    c.bench_function("design/paper_l9_round", |b| {
        b.iter(|| black_box(run_experiment(black_box(&plan)).expect("valid plan")));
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
