#![allow(missing_docs, clippy::unwrap_used)]
use trislide::{Platform, Pose, joint_vector};
fn main() {
    let machine = Platform::paper_optimum();
    let q = joint_vector(&machine, &Pose::new(0.05, 0.02, 0.03, 0.1, -0.1, 0.2)).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..20000 {
        std::hint::black_box(trislide::assembly_modes::assembly_modes(&machine, &q, &Pose::HOME).unwrap());
    }
    eprintln!("{:?}", t.elapsed() / 20000);
}
