"""The numpy peer of `trislide ik --input poses.csv --output joints.csv`: the same closed-form
IK of the built-in machine (paper optimum), vectorised, with the joint-range check, between
np.loadtxt and np.savetxt. Used to compare the batch command with what a user would write.

    python3 crates/trislide-cli/benches/numpy_ik.py poses.csv joints.csv
    python3 crates/trislide-cli/benches/numpy_ik.py --compare target/release/trislide [RUNS]

`--compare` writes 300 000 seeded random poses (about half unreachable) to a temporary
folder, then times this script and `trislide ik --input --output` (and `--json`) on them,
alternately, RUNS times each (default 7), and prints the medians and their ratios.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

RHO, BASE, HOME, STROKE, SLIDE = 300.0, 1050.0, 550.0, 330.0, 270.0  # mm


def machine():
    r_p, r_s = 2.0 * RHO / 3.0, BASE / 3.0
    beta = np.radians([0.0, 240.0, 120.0])
    n = np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], axis=1)
    u = np.stack([-np.sin(beta), np.cos(beta), np.zeros(3)], axis=1)
    starts = n * r_s - u * SLIDE / 2.0
    joints = n * r_p
    l_min = np.hypot(r_s - r_p, HOME) - STROKE / 2.0
    return starts, u, joints, l_min


def ik(poses):
    starts, u, joints, l_min = machine()
    x, y, z = poses[:, 0], poses[:, 1], poses[:, 2] + HOME
    r, p, w = (np.radians(poses[:, k]) for k in (3, 4, 5))
    cr, sr, cp, sp, cw, sw = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(w), np.sin(w)
    # R = Rz(yaw) Ry(pitch) Rx(roll), shape (N, 3, 3)
    R = np.empty((len(poses), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cw * cp, cw * sp * sr - sw * cr, cw * sp * cr + sw * sr
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sw * cp, sw * sp * sr + cw * cr, sw * sp * cr - cw * sr
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
    T = np.stack([x, y, z], axis=1)
    P = T[:, None, :] + np.einsum("nij,kj->nki", R, joints)  # (N, 3 legs, 3)
    rel = P - starts[None]
    d = np.einsum("nki,ki->nk", rel, u)
    leg = rel - d[:, :, None] * u[None]
    l = np.linalg.norm(leg, axis=2)
    reachable = np.all((d >= 0) & (d <= SLIDE) & (l >= l_min) & (l <= l_min + STROKE), axis=1)
    return np.hstack([d, l]), reachable


def compare(trislide, runs):
    rng = np.random.default_rng(11)
    lo = np.array([-150.0, -130.0, -100.0, -20.0, -20.0, -30.0])
    with tempfile.TemporaryDirectory() as folder:
        poses = os.path.join(folder, "poses.csv")
        np.savetxt(poses, rng.uniform(lo, -lo, (300_000, 6)), delimiter=",", fmt="%.17g",
                   header="x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg", comments="")
        out = os.path.join(folder, "out")
        commands = {
            "numpy": [sys.executable, __file__, poses, out],
            "trislide csv": [trislide, "ik", "--input", poses, "--output", out],
            "trislide json": [trislide, "ik", "--input", poses, "--output", out, "--json"],
        }
        times = {name: [] for name in commands}
        for _ in range(runs):
            for name, command in commands.items():
                start = time.perf_counter()
                subprocess.run(command, stderr=subprocess.DEVNULL, check=False)
                times[name].append(time.perf_counter() - start)
    medians = {name: statistics.median(t) for name, t in times.items()}
    for name, m in medians.items():
        print(f"{name:14} median {m:.3f} s over {runs} runs ({m / 0.3:.2f} us a row)")
    for name in ("trislide csv", "trislide json"):
        print(f"numpy / {name}: {medians['numpy'] / medians[name]:.1f}x")


def main():
    if sys.argv[1] == "--compare":
        compare(sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 7)
        return
    poses = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)
    q, reachable = ik(poses)
    out = np.hstack([q, reachable[:, None]])
    np.savetxt(sys.argv[2], out, delimiter=",", fmt="%.17g",
               header="d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,reachable", comments="")


if __name__ == "__main__":
    main()
