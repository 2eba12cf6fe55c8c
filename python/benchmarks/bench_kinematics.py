"""Speed of the Python package against numpy and per call, seeded and reproducible.

    python python/benchmarks/bench_kinematics.py [--runs N] [--quick]

Measures, in one process, the median of N runs (default 7) of:
- `Machine.ik` of 1 000 000 random poses (seed 42, the Rust kinematics benchmark's box:
  ±120 mm x, ±100 mm y, ±80 mm z, ±17° roll and pitch, ±29° yaw), and the same IK vectorised
  in numpy (the same outputs: joints, margins, tilt and cone angles, and reachability on
  every limit; checked to agree before timing);
- `Machine.fk` of 100 000 joint vectors (the IK of random poses, each solved from home);
- `Machine.fk_all` of 1 000 joint vectors, one call each.

Prints the per-pose and per-call medians and the numpy ratio; BENCHMARKS.md records a run
next to the Rust figures of the same session. `--quick` runs a tenth of each size.
"""

import argparse
import statistics
import time

import numpy as np

import trislide


def random_poses(n, seed):
    rng = np.random.default_rng(seed)
    half = np.array([120.0, 100.0, 80.0, 17.0, 17.0, 29.0])
    return rng.uniform(-half, half, (n, 6))


class NumpyIk:
    """The same IK as `Machine.ik`, vectorised in numpy from the machine's description: the
    joints, the tilt and cone angles, the margins, and reachability on every limit (joint
    ranges, spherical-joint cone, leg tilt range, clearance between the legs)."""

    def __init__(self, machine):
        d = machine.describe()
        self.starts = np.array([s["start_mm"] for s in d["slideways"]])
        self.u = np.array([s["direction"] for s in d["slideways"]])
        self.travel = np.array([s["travel_mm"] for s in d["slideways"]])
        self.joints = np.array(d["platform_joints_mm"])
        self.home = d["home_height_mm"]
        self.l_min, self.l_max = d["leg_length_mm"]["min"], d["leg_length_mm"]["max"]
        self.n = np.cross(self.u, [0.0, 0.0, 1.0])
        limits = d["limits"]
        self.cone = limits["spherical_joint_cone_deg"]
        self.tilt_range = limits["leg_tilt_range_deg"]
        self.clearance = limits["leg_clearance_mm"]
        # The cone axes: the legs' directions at home, carried with the platform.
        _, leg, _ = self.legs(np.zeros((1, 6)))
        self.cone_axes = leg[0] / np.linalg.norm(leg[0], axis=1)[:, None]

    def legs(self, poses):
        r, p, w = (np.radians(poses[:, k]) for k in (3, 4, 5))
        cr, sr, cp, sp, cw, sw = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(w), np.sin(w)
        R = np.empty((len(poses), 3, 3))
        R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cw * cp, cw * sp * sr - sw * cr, cw * sp * cr + sw * sr
        R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sw * cp, sw * sp * sr + cw * cr, sw * sp * cr - cw * sr
        R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
        T = poses[:, :3] + np.array([0.0, 0.0, self.home])
        P = T[:, None, :] + np.einsum("nij,kj->nki", R, self.joints)
        rel = P - self.starts[None]
        d = np.einsum("nki,ki->nk", rel, self.u)
        leg = rel - d[:, :, None] * self.u[None]
        return d, leg, (R, P)

    @staticmethod
    def segment_distance(p0, p1, q0, q1):
        """Shortest distance between segments [p0, p1] and [q0, q1], row by row (Ericson)."""
        d1, d2, r = p1 - p0, q1 - q0, p0 - q0
        a, e = (d1 * d1).sum(1), (d2 * d2).sum(1)
        b, c, f = (d1 * d2).sum(1), (d1 * r).sum(1), (d2 * r).sum(1)
        denom = a * e - b * b
        s = np.where(denom > 1e-18, np.clip((b * f - c * e) / np.where(denom > 1e-18, denom, 1), 0, 1), 0)
        t = (b * s + f) / e
        s = np.where(t < 0, np.clip(-c / a, 0, 1), np.where(t > 1, np.clip((b - c) / a, 0, 1), s))
        t = np.clip(t, 0, 1)
        gap = p0 + d1 * s[:, None] - (q0 + d2 * t[:, None])
        return np.sqrt((gap * gap).sum(1))

    def __call__(self, poses):
        d, leg, (R, P) = self.legs(poses)
        l = np.linalg.norm(leg, axis=2)
        w = leg / l[:, :, None]
        margin = np.hstack([np.minimum(d, self.travel - d), np.minimum(l - self.l_min, self.l_max - l)])
        tilt = np.degrees(np.arctan2(np.einsum("nki,ki->nk", w, self.n), w[:, :, 2]))
        axes = np.einsum("nij,kj->nki", R, self.cone_axes)
        cone = np.degrees(np.arccos(np.clip((w * axes).sum(2), -1, 1)))
        ok = (margin >= 0).all(axis=1)
        if self.cone is not None:
            ok &= (cone <= self.cone).all(axis=1)
        if self.tilt_range is not None:
            ok &= ((tilt >= self.tilt_range[0]) & (tilt <= self.tilt_range[1])).all(axis=1)
        if self.clearance is not None:
            b = P - leg
            for i, j in ((0, 1), (1, 2), (0, 2)):
                ok &= self.segment_distance(b[:, i], P[:, i], b[:, j], P[:, j]) >= self.clearance
        return np.hstack([d, l]), ok, margin, tilt, cone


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
    peer = NumpyIk(m)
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


if __name__ == "__main__":
    main()
