"""Speed of the Python package against numpy and per call, seeded and reproducible.

    python python/benchmarks/bench_kinematics.py [--runs N] [--quick]

Measures, in one process, the median of N runs (default 7) of:
- `Machine.ik` of 1 000 000 random poses (seed 42, the Rust kinematics benchmark's box:
  ±120 mm x, ±100 mm y, ±80 mm z, ±17° roll and pitch, ±29° yaw), and the same IK vectorised
  in numpy (the same outputs: joints, margins, tilt and cone angles, and reachability on
  every limit; checked to agree before timing);
- `Machine.ik(poses, outputs=("joints", "reachable"))` of the same poses against a numpy IK
  that computes only those two (joints, and reachability on every limit);
- `Machine.fk` of 100 000 joint vectors (the IK of random poses, each solved from home);
- `Machine.fk_all` of 1 000 joint vectors, one call each, and of 200 joint vectors as one
  (200, 6) array against `Machine.fk` of the same 200 (each from home): 200 of the box above
  and 200 of the README's ±50 mm/° box.

Prints the per-pose and per-call medians and the numpy ratio; BENCHMARKS.md records a run
next to the Rust figures of the same session. `--quick` runs a tenth of each size.
"""

import argparse
import pathlib
import sys
import statistics
import time

import numpy as np

import trislide

# The numpy peer is the tests' independent reference IK.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
from numpy_ik import NumpyIk  # noqa: E402


def random_poses(n, seed):
    rng = np.random.default_rng(seed)
    half = np.array([120.0, 100.0, 80.0, 17.0, 17.0, 29.0])
    return rng.uniform(-half, half, (n, 6))


def median_time(f, runs):
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    scale = 10 if args.quick else 1
    m = trislide.Machine.default()

    poses = random_poses(1_000_000 // scale, 42)
    peer = NumpyIk(m).ik
    mine = m.ik(poses)
    theirs = peer(poses)
    for got, want in zip((mine.joints, mine.margin_mm, mine.tilt_deg, mine.cone_deg), theirs[:1] + theirs[2:]):
        assert np.allclose(got, want, atol=1e-9), "the peer computes something else"
    agree = np.count_nonzero(mine.reachable == theirs[1])
    assert agree >= len(poses) - 10, f"reachability differs on {len(poses) - agree} poses"
    ik = median_time(lambda: m.ik(poses), args.runs)
    numpy_ik = median_time(lambda: peer(poses), args.runs)
    n = len(poses)
    print(f"ik        {n} poses: {ik * 1e3:8.1f} ms, {ik / n * 1e9:7.1f} ns a pose")
    print(f"numpy ik  {n} poses: {numpy_ik * 1e3:8.1f} ms, {numpy_ik / n * 1e9:7.1f} ns a pose")
    print(f"numpy / trislide: {numpy_ik / ik:.1f}x ({np.count_nonzero(mine.reachable)} reachable)")

    lean = median_time(lambda: m.ik(poses, outputs=("joints", "reachable")), args.runs)
    lean_peer = NumpyIk(m).joints_and_reachable
    q, ok = lean_peer(poses)
    assert np.allclose(q, mine.joints, atol=1e-9), "the lean peer computes something else"
    assert np.count_nonzero(ok == mine.reachable) >= len(poses) - 10
    numpy_lean = median_time(lambda: lean_peer(poses), args.runs)
    print(f"ik joints+reachable {n} poses: {lean * 1e3:8.1f} ms, {lean / n * 1e9:7.1f} ns a pose")
    print(f"numpy joints+reachable {n} poses: {numpy_lean * 1e3:8.1f} ms, {numpy_lean / n * 1e9:7.1f} ns a pose")
    print(f"numpy / trislide (joints and reachability): {numpy_lean / lean:.1f}x")

    reachable = random_poses(400_000 // scale, 43)
    reachable = reachable[m.ik(reachable).reachable][: 100_000 // scale]
    joints = m.ik(reachable).joints
    # Each row solved from home: rows more than 10 mm apart are independent.
    fk = median_time(lambda: m.fk(joints), args.runs)
    result = m.fk(joints)
    assert result.converged.all()
    print(f"fk        {len(joints)} joint vectors: {fk * 1e3:8.1f} ms, {fk / len(joints) * 1e6:6.2f} us a vector")

    few = joints[: 1000 // scale]

    def all_modes():
        for q in few:
            m.fk_all(q)

    fk_all = median_time(all_modes, args.runs)
    print(f"fk_all    {len(few)} calls: {fk_all * 1e3:8.1f} ms, {fk_all / len(few) * 1e6:6.2f} us a call")

    # 200 rows of the box above, and 200 of the README's ±50 mm/° box (larger angles: the
    # FK from home takes more iterations there, every mode about as long).
    wide = np.random.default_rng(44).uniform(-50.0, 50.0, (2000, 6))
    wide = m.ik(wide[m.ik(wide).reachable][:200]).joints
    for name, two_hundred in (("kinematics box", joints[:200]), ("±50 mm/° box", wide)):
        batch_all = median_time(lambda: m.fk_all(two_hundred), args.runs)
        batch_fk = median_time(lambda: m.fk(two_hundred), args.runs)
        print(
            f"fk_all (200, 6) of the {name}: {batch_all * 1e3:7.2f} ms, fk (200, 6): "
            f"{batch_fk * 1e3:7.2f} ms, {batch_all / batch_fk:.1f}x a row"
        )


if __name__ == "__main__":
    main()
