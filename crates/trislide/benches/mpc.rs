//! One predictive-cueing solve: the default 4 s horizon in 7 steps growing by 1.35 from
//! 0.2 s, 3 s horizons in 7 steps growing by 1.25 and in 15 equal steps of 0.2 s, and a 2 s
//! horizon in 0.25 s steps, on the paper's optimum, mid-braking (the vehicle at −0.8 g held
//! over the horizon), the solver kept from the previous solve as the real-time loop keeps it.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use trislide::Machine;
use trislide::drive::mpc::{MpcOptions, Planner, Request, Solving};
use trislide::drive::offline::drive_options;

fn solve(c: &mut Criterion) {
    for (horizon, step, growth) in [
        (4.0, 0.2, 1.35),
        (3.0, 0.2, 1.25),
        (3.0, 0.2, 1.0),
        (2.0, 0.25, 1.0),
    ] {
        let mut machine = Machine::paper_optimum();
        machine.mpc.horizon = horizon;
        machine.mpc.step = step;
        machine.mpc.step_growth = growth;
        one(c, &machine);
    }
}

fn one(c: &mut Criterion, machine: &Machine) {
    let options = drive_options(machine, 1000.0, 2.0, 0.1, false).expect("options");
    let mpc = MpcOptions {
        params: machine.mpc,
        perception: machine.perception,
        solving: Solving::Inline,
    };
    let config = options.planner_config(&machine.platform, &mpc);
    let mut planner = Planner::new(machine.platform.clone(), config).expect("planner");
    let n = planner.steps();
    let g = machine.cueing.gravity;
    let mut request = Request {
        t0: 0.0,
        position: [0.0; 7],
        rate: [0.0; 7],
        error: [0.0; 15],
        reference: vec![[-0.8 * g, 0.0, 0.0, 0.0, 0.0, 0.0]; n],
        linearise_about: vec![[0.0; 6]; n + 1],
        passed: Vec::new(),
        passed_acceleration: Vec::new(),
        passed_spread: Vec::new(),
    };
    // Half a second into the braking, from the plans themselves.
    let mut plan = None;
    for k in 0..25 {
        let outcome = planner.solve(&request);
        let p = outcome.plan.expect("a plan");
        let t = (k + 1) as f64 * 0.02;
        let (position, rate, _) = p.at(t);
        request.t0 = t;
        request.position = position;
        request.rate = rate;
        request.linearise_about = (0..=n)
            .map(|i| {
                let q = p.at(t + p.boundaries[i]).0;
                std::array::from_fn(|j| q[j])
            })
            .collect();
        plan = Some(p);
    }
    assert!(plan.is_some());
    let name = if machine.mpc.step_growth == 1.0 {
        format!(
            "mpc solve, {} s horizon, {} steps (braking)",
            machine.mpc.horizon,
            machine.mpc.steps()
        )
    } else {
        format!(
            "mpc solve, {} s horizon, {} steps from {} s growing {} (braking)",
            machine.mpc.horizon,
            machine.mpc.steps(),
            machine.mpc.step,
            machine.mpc.step_growth
        )
    };
    c.bench_function(&name, |b| {
        b.iter(|| {
            let outcome = planner.solve(std::hint::black_box(&request));
            assert!(outcome.plan.is_some());
        });
    });
}

criterion_group!(benches, solve);
criterion_main!(benches);
