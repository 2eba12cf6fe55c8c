"""The 3-PRPS inverse kinematics written again in numpy, from the machine's description alone:
the independent reference of the tests and the numpy peer of the benchmark.

Carriage i slides along u_i from a_i; its leg turns about u_i, so the leg lies in the plane
through b_i normal to u_i: d_i = (P_i - a_i) . u_i and l_i = |P_i - a_i - d_i u_i|, with
P_i = T + R p_i, T = (x, y, z + Z_h) and R = Rz(yaw) Ry(pitch) Rx(roll) (SPEC.md)."""

import numpy as np


def rotation(poses):
    """R = Rz(yaw) Ry(pitch) Rx(roll), shape (N, 3, 3), from poses in degrees."""
    r, p, w = (np.radians(poses[:, k]) for k in (3, 4, 5))
    cr, sr, cp, sp, cw, sw = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(w), np.sin(w)
    R = np.empty((len(poses), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cw * cp, cw * sp * sr - sw * cr, cw * sp * cr + sw * sr
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sw * cp, sw * sp * sr + cw * cr, sw * sp * cr - cw * sr
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
    return R


def segment_distance(p0, p1, q0, q1):
    """Shortest distance between segments [p0, p1] and [q0, q1], row by row (Ericson)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e = (d1 * d1).sum(1), (d2 * d2).sum(1)
    b, c, f = (d1 * d2).sum(1), (d1 * r).sum(1), (d2 * r).sum(1)
    denom = a * e - b * b
    safe = np.where(denom > 1e-18, denom, 1.0)
    s = np.where(denom > 1e-18, np.clip((b * f - c * e) / safe, 0, 1), 0)
    t = (b * s + f) / e
    s = np.where(t < 0, np.clip(-c / a, 0, 1), np.where(t > 1, np.clip((b - c) / a, 0, 1), s))
    t = np.clip(t, 0, 1)
    gap = p0 + d1 * s[:, None] - (q0 + d2 * t[:, None])
    return np.sqrt((gap * gap).sum(1))


class NumpyIk:
    """The IK of one machine, vectorised: `ik(poses)` gives the joints (N, 6) mm,
    reachability on every limit (N,), margins (N, 6) mm, tilt and cone angles (N, 3) deg."""

    def __init__(self, machine):
        d = machine.describe()
        self.starts = np.array([s["start_mm"] for s in d["slideways"]])
        self.u = np.array([s["direction"] for s in d["slideways"]])
        self.travel = np.array([s["travel_mm"] for s in d["slideways"]])
        self.joints = np.array(d["platform_joints_mm"])
        self.home = d["home_height_mm"]
        self.l_range = (d["leg_length_mm"]["min"], d["leg_length_mm"]["max"])
        # The tilt is measured about u_i from the upright direction in the plane normal to
        # u_i, positive towards u_i x upright.
        up = np.array([0.0, 0.0, 1.0])
        self.upright = up - (self.u @ up)[:, None] * self.u
        self.upright /= np.linalg.norm(self.upright, axis=1)[:, None]
        self.n = np.cross(self.u, self.upright)
        limits = d["limits"]
        self.cone_limit = limits["spherical_joint_cone_deg"]
        self.tilt_range = limits["leg_tilt_range_deg"]
        self.clearance = limits["leg_clearance_mm"]
        # The cone axes: the legs' directions at home, carried with the platform.
        _, leg, _, _ = self.legs(np.zeros((1, 6)))
        self.cone_axes = leg[0] / np.linalg.norm(leg[0], axis=1)[:, None]

    def legs(self, poses):
        """Carriage coordinates (N, 3), leg vectors b_i -> P_i (N, 3, 3), arms R p_i and R."""
        T = poses[:, :3] + np.array([0.0, 0.0, self.home])
        R = rotation(poses)
        arms = np.einsum("nij,kj->nki", R, self.joints)
        rel = T[:, None, :] + arms - self.starts[None]
        d = np.einsum("nki,ki->nk", rel, self.u)
        leg = rel - d[:, :, None] * self.u[None]
        return d, leg, arms, R

    def ik(self, poses):
        d, leg, arms, R = self.legs(poses)
        l = np.linalg.norm(leg, axis=2)
        w = leg / l[:, :, None]
        lo, hi = self.l_range
        margin = np.hstack([np.minimum(d, self.travel - d), np.minimum(l - lo, hi - l)])
        tilt = np.degrees(np.arctan2(np.einsum("nki,ki->nk", w, self.n), np.einsum("nki,ki->nk", w, self.upright)))
        axes = np.einsum("nij,kj->nki", R, self.cone_axes)
        cone = np.degrees(np.arccos(np.clip((w * axes).sum(2), -1, 1)))
        ok = (margin >= 0).all(axis=1)
        if self.cone_limit is not None:
            ok &= (cone <= self.cone_limit).all(axis=1)
        if self.tilt_range is not None:
            ok &= ((tilt >= self.tilt_range[0]) & (tilt <= self.tilt_range[1])).all(axis=1)
        if self.clearance is not None:
            P = (poses[:, :3] + np.array([0.0, 0.0, self.home]))[:, None, :] + arms
            b = P - leg
            for i, j in ((0, 1), (1, 2), (0, 2)):
                ok &= segment_distance(b[:, i], P[:, i], b[:, j], P[:, j]) >= self.clearance
        return np.hstack([d, l]), ok, margin, tilt, cone

    def joints_and_reachable(self, poses):
        """Only the joints (N, 6) mm and reachability (N,) on every limit: the tilt and cone
        angles computed only where the machine limits them, no margins kept."""
        d, leg, arms, R = self.legs(poses)
        l = np.sqrt(np.einsum("nki,nki->nk", leg, leg))
        lo, hi = self.l_range
        ok = ((d >= 0) & (d <= self.travel) & (l >= lo) & (l <= hi)).all(axis=1)
        if self.cone_limit is not None or self.tilt_range is not None or self.clearance is not None:
            _, full, _, _, _ = self.ik(poses)
            ok &= full
        return np.hstack([d, l]), ok

    def jacobian(self, pose):
        """q̇ = J (v, ω), SI: a carriage moves with its joint's velocity along u_i, a leg with
        that velocity's component along the leg (the carriage moves normal to the leg)."""
        _, leg, arms, _ = self.legs(np.asarray(pose, dtype=float)[None])
        w = leg[0] / np.linalg.norm(leg[0], axis=1)[:, None]
        m = arms[0] / 1000.0
        rows = [np.hstack([self.u[i], np.cross(m[i], self.u[i])]) for i in range(3)]
        rows += [np.hstack([w[i], np.cross(m[i], w[i])]) for i in range(3)]
        return np.array(rows)
