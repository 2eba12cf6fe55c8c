//! Synthesis speed: the shipped example spec (`plans/driving-simulator.toml`: five variables,
//! 729 grid poses and one listed, a dexterity floor, the heave-and-roll motion within the
//! ratings, four objectives) to its converged front with the spec's own settings (80 designs
//! for 60 generations, seed 1). Target: under 60 s on the 2-core machine.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use trislide::description::synthesis_spec::load_spec;
use trislide::design::synthesis::synthesize;

fn bench_synthesis(c: &mut Criterion) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans/driving-simulator.toml");
    let file = load_spec(&path).expect("the example spec");
    let mut group = c.benchmark_group("synthesis");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(60));
    group.bench_function("driving_simulator_spec_80x60", |b| {
        b.iter(|| black_box(synthesize(&file.spec, &file.options, &|_| {}).ok()));
    });
    group.finish();
}

criterion_group!(benches, bench_synthesis);
criterion_main!(benches);
