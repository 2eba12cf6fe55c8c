"""The exported models, loaded where users load them: MuJoCo (the `mujoco` package) and
Pinocchio (`pin`), checked against trislide's own kinematics and dynamics.

Needs the `trislide` binary (TRISLIDE_BIN, else target/{debug,release}/trislide) and the
`mujoco` package; the Pinocchio checks run where `pin` is installed.

    pip install mujoco pin pytest numpy && pytest -q tests/export
"""

import csv
import io
import os
import pathlib
import subprocess

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

ROOT = pathlib.Path(__file__).resolve().parents[2]

# A machine with three unequal slideways at odd angles, off the ground plane, every limit and
# a full inertia tensor: nothing in the model may rely on the symmetric layout.
UNEVEN = (ROOT / "tests" / "fixtures" / "uneven.toml").read_text()

POSE = ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"]
JOINTS = ["d1", "d2", "d3", "l1", "l2", "l3"]
EFFORTS = ["slide1_N", "slide2_N", "slide3_N", "leg1_N", "leg2_N", "leg3_N"]


def binary():
    given = os.environ.get("TRISLIDE_BIN")
    if given:
        return given
    built = [ROOT / "target" / p / "trislide" for p in ("release", "debug")]
    built = [b for b in built if b.exists()]
    if not built:
        pytest.skip("no trislide binary: cargo build, or set TRISLIDE_BIN")
    return str(max(built, key=lambda b: b.stat().st_mtime))


def trislide(*args, ok=(0, 1)):
    done = subprocess.run([binary(), *map(str, args)], capture_output=True, text=True)
    assert done.returncode in ok, f"trislide {' '.join(map(str, args))}: {done.stderr}"
    return done


@pytest.fixture(scope="module", params=["paper-optimum", "uneven"])
def machine(request, tmp_path_factory):
    """(platform arguments, the MJCF path, the model) of each machine, without friction (the
    checks against trislide's frictionless dynamics)."""
    folder = tmp_path_factory.mktemp(request.param)
    if request.param == "uneven":
        description = folder / "uneven.toml"
        description.write_text(UNEVEN)
        platform = ["--platform", description]
    else:
        platform = []
    path = folder / "machine.xml"
    trislide(*platform, "export", "mjcf", "--no-friction", "-o", path)
    return platform, path, mujoco.MjModel.from_xml_path(str(path))


@pytest.fixture(scope="module", params=["paper-optimum", "uneven"])
def with_friction(request, tmp_path_factory):
    """(platform arguments, the MJCF path, the model) of each machine as exported by
    default: with its friction."""
    folder = tmp_path_factory.mktemp(request.param + "-friction")
    if request.param == "uneven":
        description = folder / "uneven.toml"
        description.write_text(UNEVEN)
        platform = ["--platform", description]
    else:
        platform = []
    path = folder / "machine.xml"
    trislide(*platform, "export", "mjcf", "-o", path)
    return platform, path, mujoco.MjModel.from_xml_path(str(path))


def write_csv(path, header, rows):
    np.savetxt(path, rows, delimiter=",", fmt="%.17g", header=",".join(header), comments="")


def read_csv(text):
    rows = list(csv.DictReader(io.StringIO(text)))
    return rows


def qpos_of(platform, poses, folder):
    """`trislide export qpos` of the poses, (N, nq)."""
    path = folder / "poses.csv"
    write_csv(path, POSE, poses)
    rows = read_csv(trislide(*platform, "export", "qpos", "--input", path).stdout)
    return np.array([[float(v) for v in r.values()] for r in rows])


def rotation(pose):
    r, p, w = np.radians(pose[3:])
    cr, sr, cp, sp, cw, sw = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(w), np.sin(w)
    return np.array(
        [
            [cw * cp, cw * sp * sr - sw * cr, cw * sp * cr + sw * sr],
            [sw * cp, sw * sp * sr + cw * cr, sw * sp * cr - cw * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def home_height(platform):
    import json

    return json.loads(trislide(*platform, "describe", "--json").stdout)["home_height_mm"] / 1000


def reachable_poses(platform, n, seed, scale=1.0):
    rng = np.random.default_rng(seed)
    half = np.array([60.0, 50.0, 40.0, 8.0, 8.0, 12.0]) * scale
    poses = rng.uniform(-half, half, (4 * n, 6))
    path = pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / f"trislide-export-{os.getpid()}.csv"
    write_csv(path, POSE, poses)
    rows = read_csv(trislide(*platform, "ik", "--input", path).stdout)
    path.unlink()
    keep = [k for k, r in enumerate(rows) if r["reachable"] == "true"]
    assert len(keep) >= n
    return poses[keep[:n]]


def loop_gap(model, data):
    """The largest loop gap (m): every equality row's violation after mj_forward."""
    return np.abs(data.efc_pos[: data.ne]).max()


def test_the_model_has_the_layout_users_script_against(machine):
    _, _, m = machine
    names = [m.joint(i).name for i in range(m.njnt)]
    assert names == ["d1", "tilt1", "l1", "platform_ball", "d2", "tilt2", "l2", "d3", "tilt3", "l3"]
    assert [m.actuator(i).name for i in range(m.nu)] == JOINTS
    assert m.nq == 13 and m.nv == 12 and m.neq == 2
    assert m.opt.timestep <= 5e-4 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for name in ("tip1", "tip2", "tip3", "joint1", "joint2", "joint3", "platform_frame"):
        m.site(name)
    assert m.body(0).name == "world" and m.body(1).name == "base" and m.body_parentid[1] == 0


def test_qpos_closes_the_loops_and_puts_the_platform_at_the_pose(machine, tmp_path):
    platform, _, m = machine
    poses = reachable_poses(platform, 40, 1)
    qpos = qpos_of(platform, poses, tmp_path)
    assert qpos.shape == (40, 13)
    d = mujoco.MjData(m)
    z0 = home_height(platform)
    for pose, q in zip(poses, qpos):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        assert loop_gap(m, d) < 1e-9
        site = d.site("platform_frame")
        want = np.array([pose[0] / 1000, pose[1] / 1000, z0 + pose[2] / 1000])
        np.testing.assert_allclose(site.xpos, want, atol=1e-9)
        np.testing.assert_allclose(site.xmat.reshape(3, 3), rotation(pose), atol=1e-9)
    # The joint values are the IK's, in metres and radians.
    path = tmp_path / "p.csv"
    write_csv(path, POSE, poses)
    ik = read_csv(trislide(*platform, "ik", "--input", path).stdout)
    for q, row in zip(qpos, ik):
        np.testing.assert_allclose(q[[0, 7, 10]], [float(row[k]) / 1000 for k in ("d1_mm", "d2_mm", "d3_mm")], atol=1e-12)
        np.testing.assert_allclose(q[[2, 9, 12]], [float(row[k]) / 1000 for k in ("l1_mm", "l2_mm", "l3_mm")], atol=1e-12)


def motion(t):
    """A smooth motion on all six axes (mm, deg) with its exact rates and accelerations."""
    a = np.array([40.0, 30.0, 25.0, 5.0, 4.0, 6.0])
    w = 2 * np.pi * np.array([0.7, 0.9, 1.1, 0.5, 0.6, 0.8])
    s, c = np.sin(w * t[:, None]), np.cos(w * t[:, None])
    return a * s, a * w * c, -a * w**2 * s


def gentle_motion(t):
    """A heave of 20 mm at 0.5 Hz with a roll of 3° at 0.3 Hz (mm, deg), with its exact rates
    and accelerations."""
    a = np.array([0.0, 0.0, 20.0, 3.0, 0.0, 0.0])
    w = 2 * np.pi * np.array([1.0, 1.0, 0.5, 0.3, 1.0, 1.0])
    s, c = np.sin(w * t[:, None]), np.cos(w * t[:, None])
    return a * s, a * w * c, -a * w**2 * s


def trislide_dynamics(platform, t, folder, motion=motion, friction=False):
    poses, rates, accelerations = motion(t)
    path = folder / "motion.csv"
    header = ["t_s", *POSE, "vx_mm_s", "vy_mm_s", "vz_mm_s", "vroll_deg_s", "vpitch_deg_s", "vyaw_deg_s",
              "ax_mm_s2", "ay_mm_s2", "az_mm_s2", "aroll_deg_s2", "apitch_deg_s2", "ayaw_deg_s2"]
    write_csv(path, header, np.hstack([t[:, None], poses, rates, accelerations]))
    flags = [] if friction else ["--no-friction"]
    rows = read_csv(trislide(*platform, "dynamics", "--trajectory", path, *flags, "-o", "-").stdout)
    get = lambda names: np.array([[float(r[n]) for n in names] for r in rows])  # noqa: E731
    joints = get([j + "_mm" for j in JOINTS]) / 1000
    speeds = get([j + "_mm_s" for j in JOINTS]) / 1000
    accels = get([j + "_mm_s2" for j in JOINTS]) / 1000
    return poses, joints, speeds, accels, get(EFFORTS)


ACTUATED_DOFS = None


def dofs(m):
    """The velocity indices of the six actuated joints."""
    return [m.jnt_dofadr[m.joint(name).id] for name in JOINTS]


def loop_jacobian(m, d):
    """The 6 x nv Jacobian of the two loop gaps (tip_k - joint_k)."""
    rows = []
    for k in (2, 3):
        jt, jj = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jt, None, d.site(f"tip{k}").id)
        mujoco.mj_jacSite(m, d, jj, None, d.site(f"joint{k}").id)
        rows.append(jt - jj)
    return np.vstack(rows)


def tree_state(m, d, q, speeds, accels):
    """qvel and qacc of the open tree for the actuated joints' speeds and accelerations: the
    loop gaps' velocity and acceleration are zero (the acceleration's bias term by central
    differences of the loop Jacobian along qvel)."""
    S = np.zeros((6, m.nv))
    S[range(6), dofs(m)] = 1.0
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    Jc = loop_jacobian(m, d)
    A = np.vstack([Jc, S])
    qvel = np.linalg.solve(A, np.concatenate([np.zeros(6), speeds]))
    h = 1e-6
    jac = []
    for sign in (1, -1):
        qq = q.copy()
        mujoco.mj_integratePos(m, qq, sign * qvel, h)
        d.qpos[:] = qq
        mujoco.mj_forward(m, d)
        jac.append(loop_jacobian(m, d))
    bias = (jac[0] - jac[1]) / (2 * h) @ qvel
    qacc = np.linalg.solve(A, np.concatenate([-bias, accels]))
    return qvel, qacc, S, Jc


def test_closed_chain_inverse_dynamics_is_trislides(machine, tmp_path):
    platform, _, m = machine
    t = np.linspace(0.0, 2.0, 41)
    poses, _, speeds, accels, efforts = trislide_dynamics(platform, t, tmp_path)
    qpos = qpos_of(platform, poses, tmp_path)
    d = mujoco.MjData(m)
    peak = np.abs(efforts).max()
    worst = 0.0
    for k in range(len(t)):
        qvel, qacc, S, Jc = tree_state(m, d, qpos[k], speeds[k], accels[k])
        d.qpos[:], d.qvel[:], d.qacc[:] = qpos[k], qvel, qacc
        flags = m.opt.disableflags
        m.opt.disableflags = flags | int(mujoco.mjtDisableBit.mjDSBL_EQUALITY)
        mujoco.mj_inverse(m, d)
        m.opt.disableflags = flags
        # qfrc_inverse = Sᵀ τ + Jcᵀ λ: the actuator efforts and the loops' forces.
        solution = np.linalg.solve(np.hstack([S.T, Jc.T]), d.qfrc_inverse)
        worst = max(worst, np.abs(solution[:6] - efforts[k]).max())
    assert worst < 1e-6 * peak, (worst, peak)


def test_feedforward_efforts_drive_mujoco_along_the_motion(machine, tmp_path):
    """Open loop: the efforts of `trislide dynamics` drive MuJoCo's forward dynamics of the
    model along the motion for 2 s. The machine under force control alone is unstable (an
    error doubles in about 0.2 s), so the replay integrates with RK4 and the efforts at each
    step's middle; the model's own implicitfast, a first-order scheme, drifts by some 20 mm
    over the 2 s on this brisk motion (measured), which is the integrator's error, not the
    model's (on a gentle motion it stays within 1 mm: the next test)."""
    platform, _, m = machine
    step = m.opt.timestep
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    t = np.arange(0.0, 2.0 + step / 4, step / 2)
    poses, _, speeds, accels, efforts = trislide_dynamics(platform, t, tmp_path)
    checks = list(range(0, len(t), 40))
    qpos = qpos_of(platform, poses[checks], tmp_path)
    d = mujoco.MjData(m)
    qvel, _, _, _ = tree_state(m, d, qpos[0], speeds[0], accels[0])
    mujoco.mj_resetData(m, d)
    d.qpos[:], d.qvel[:] = qpos[0], qvel
    z0 = home_height(platform)
    worst = 0.0
    for k in range((len(t) - 1) // 2):
        d.ctrl[:] = efforts[2 * k + 1]
        mujoco.mj_step(m, d)
        if (2 * k + 2) % 40 == 0:
            mujoco.mj_forward(m, d)
            want = poses[2 * k + 2]
            target = np.array([want[0] / 1000, want[1] / 1000, z0 + want[2] / 1000])
            worst = max(worst, np.linalg.norm(d.site("platform_frame").xpos - target))
            assert loop_gap(m, d) < 1e-6
    assert worst < 1e-3, worst


def test_the_model_as_exported_follows_a_gentle_motion_under_its_efforts(machine, tmp_path):
    """The model's own integrator (implicitfast, 0.5 ms) with the efforts held over each step
    follows a heave-and-roll within 1 mm for 2 s."""
    platform, path, _ = machine
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    step = m.opt.timestep
    t = np.arange(0.0, 2.0 + step / 2, step)
    poses, _, speeds, accels, efforts = trislide_dynamics(platform, t, tmp_path, gentle_motion)
    q0 = qpos_of(platform, poses[:1], tmp_path)[0]
    d = mujoco.MjData(m)
    qvel, _, _, _ = tree_state(m, d, q0, speeds[0], accels[0])
    mujoco.mj_resetData(m, d)
    d.qpos[:], d.qvel[:] = q0, qvel
    z0 = home_height(platform)
    worst = 0.0
    for k in range(len(t) - 1):
        d.ctrl[:] = efforts[k]
        mujoco.mj_step(m, d)
        if (k + 1) % 40 == 0:
            mujoco.mj_forward(m, d)
            want = poses[k + 1]
            target = np.array([want[0] / 1000, want[1] / 1000, z0 + want[2] / 1000])
            worst = max(worst, np.linalg.norm(d.site("platform_frame").xpos - target))
    assert worst < 1e-3, worst


def test_the_default_configuration_is_home_with_the_loops_closed(with_friction):
    """`mj_resetData` (qpos0, where the viewer opens) is home: the loops closed, the platform
    frame at home height with {B}'s axes, and the same values as the `home` keyframe."""
    platform, _, m = with_friction
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    assert loop_gap(m, d) < 1e-6
    assert loop_gap(m, d) < 1e-12  # placed, not pulled together
    site = d.site("platform_frame")
    np.testing.assert_allclose(site.xpos, [0.0, 0.0, home_height(platform)], atol=1e-12)
    np.testing.assert_allclose(site.xmat.reshape(3, 3), np.eye(3), atol=1e-12)
    np.testing.assert_allclose(m.qpos0, m.key("home").qpos, atol=1e-15)
    # A second step stays closed: the model at rest under gravity is held by nothing else
    # than its loops for one step (no NaN, no jump).
    mujoco.mj_step(m, d)
    assert np.isfinite(d.qacc).all() and loop_gap(m, d) < 1e-6


def heave(t):
    """The done-when motion: a heave of 30 mm amplitude at 0.5 Hz from rest at home,
    z = 30 (1 - cos ωt) mm, with its exact rate and acceleration."""
    w = 2 * np.pi * 0.5
    z = np.zeros((len(t), 6))
    v, a = z.copy(), z.copy()
    z[:, 2] = 30.0 * (1 - np.cos(w * t))
    v[:, 2] = 30.0 * w * np.sin(w * t)
    a[:, 2] = 30.0 * w**2 * np.cos(w * t)
    return z, v, a


def test_the_model_with_friction_follows_a_heave_under_the_efforts_with_friction(with_friction, tmp_path):
    """The exported model with its friction (joint damping and frictionloss), from the home
    keyframe at rest, driven by trislide's efforts with friction held over each step of the
    model's own integrator: on the default machine it stays within 5 mm of a 30 mm, 0.5 Hz
    heave for 2 s. The same efforts on the frictionless model end several times farther off,
    on both machines (the friction matters, and the model has it).

    MuJoCo's dry friction is a true Coulomb force; trislide smooths sign(q̇) over 5 mm/s, so
    the two differ while a joint is that slow (the start from rest, the top of the heave):
    with the machine unstable under force control the difference grows (measured: 1.5 mm on
    the default machine, 7.6 mm on the uneven one, whose legs have Coulomb friction and its
    slides none)."""
    platform, path, m = with_friction
    step = m.opt.timestep
    t = np.arange(0.0, 2.0 + step / 2, step)
    poses, _, _, _, efforts = trislide_dynamics(platform, t, tmp_path, heave, friction=True)
    z0 = home_height(platform)

    def run(model):
        d = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
        worst = 0.0
        for k in range(len(t) - 1):
            d.ctrl[:] = efforts[k]
            mujoco.mj_step(model, d)
            if (k + 1) % 20 == 0:
                want = poses[k + 1]
                target = np.array([want[0] / 1000, want[1] / 1000, z0 + want[2] / 1000])
                worst = max(worst, np.linalg.norm(d.site("platform_frame").xpos - target))
        return worst

    with_it = run(m)
    if not platform:
        assert with_it < 5e-3, with_it
    frictionless = tmp_path / "frictionless.xml"
    trislide(*platform, "export", "mjcf", "--no-friction", "-o", frictionless)
    without_it = run(mujoco.MjModel.from_xml_path(str(frictionless)))
    assert with_it < 0.2 * without_it, (with_it, without_it)


pin = None
try:
    import pinocchio as pin  # noqa: F811
except ImportError:  # pragma: no cover - where pin does not install
    pass


@pytest.mark.skipif(pin is None, reason="pin (Pinocchio) is not installed")
def test_pinocchio_reads_the_mjcf_and_its_loops_close_at_home(machine):
    _, path, m = machine
    model, constraints, *_ = pin.buildModelAndConstraintsFromMJCF(str(path))
    assert len(constraints) == 2
    # MuJoCo's home keyframe, with the ball's quaternion as Pinocchio orders it (x, y, z, w).
    q = m.key("home").qpos.copy()
    ball = m.jnt_qposadr[m.joint("platform_ball").id]
    q[ball : ball + 4] = np.roll(q[ball : ball + 4], -1)
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    for c in constraints:
        a = data.oMi[c.joint1_id] * c.joint1_placement
        b = data.oMi[c.joint2_id] * c.joint2_placement
        assert np.linalg.norm(a.translation - b.translation) < 1e-9


@pytest.mark.skipif(pin is None, reason="pin (Pinocchio) is not installed")
def test_the_urdf_tree_and_its_yaml_close_at_home(machine, tmp_path):
    platform, _, m = machine
    urdf = tmp_path / "machine.urdf"
    trislide(*platform, "export", "urdf", "-o", urdf)
    yaml_text = urdf.with_suffix(".yaml").read_text()
    assert "closed_loop:" in yaml_text and "[tip2, joint2]" in yaml_text and "name_mot: [d1, d2, d3, l1, l2, l3]" in yaml_text
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    # `export qpos --urdf` gives the URDF's joint values of each pose, by joint name.
    poses = reachable_poses(platform, 20, 3)
    path = tmp_path / "poses.csv"
    write_csv(path, POSE, poses)
    rows = read_csv(trislide(*platform, "export", "qpos", "--urdf", "--input", path).stdout)
    z0 = home_height(platform)
    for pose, row in zip(poses, rows):
        q = pin.neutral(model)
        for j in range(1, model.njoints):
            q[model.joints[j].idx_q] = float(row[model.names[j]])
        pin.framesForwardKinematics(model, data, q)
        for k in (2, 3):
            tip = data.oMf[model.getFrameId(f"tip{k}")].translation
            joint = data.oMf[model.getFrameId(f"joint{k}")].translation
            assert np.linalg.norm(tip - joint) < 1e-9
        frame = data.oMf[model.getFrameId("platform_frame")]
        np.testing.assert_allclose(frame.translation, [pose[0] / 1000, pose[1] / 1000, z0 + pose[2] / 1000], atol=1e-9)
        np.testing.assert_allclose(frame.rotation, rotation(pose), atol=1e-9)


def test_a_machine_without_mass_needs_kinematic_only(tmp_path):
    description = tmp_path / "bare.toml"
    description.write_text(UNEVEN.split("[mass]")[0])
    failed = trislide("--platform", description, "export", "mjcf", "-o", tmp_path / "m.xml", ok=(2,))
    assert "[mass]" in failed.stderr and "kinematic-only" in failed.stderr
    trislide("--platform", description, "export", "mjcf", "--kinematic-only", "-o", tmp_path / "m.xml")
    text = (tmp_path / "m.xml").read_text()
    assert "Kinematic only" in text
    mujoco.MjModel.from_xml_path(str(tmp_path / "m.xml"))


@pytest.mark.skipif(pin is None, reason="pin (Pinocchio) is not installed")
def test_the_urdf_visuals_are_the_mjcf_shapes_where_the_bodies_are(machine, tmp_path):
    """Pinocchio's visual model of the URDF: every link that has a shape in the MJCF has one,
    and at a pose each platform edge's cylinder spans its two spherical joints (its middle
    between them, its axis along them, its length their distance)."""
    platform, _, _ = machine
    urdf = tmp_path / "machine.urdf"
    trislide(*platform, "export", "urdf", "-o", urdf)
    model = pin.buildModelFromUrdf(str(urdf))
    visual = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL)
    assert visual.ngeoms == 4 + 9 + 3
    data, vdata = model.createData(), None
    vdata = pin.GeometryData(visual)
    pose = reachable_poses(platform, 1, 5)[0]
    path = tmp_path / "pose.csv"
    write_csv(path, POSE, [pose])
    row = read_csv(trislide(*platform, "export", "qpos", "--urdf", "--input", path).stdout)[0]
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        q[model.joints[j].idx_q] = float(row[model.names[j]])
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, visual, vdata)
    platform_link = model.getFrameId("platform")
    edges = [k for k in range(visual.ngeoms) if visual.geometryObjects[k].parentFrame == platform_link]
    assert len(edges) == 3
    joints = [data.oMf[model.getFrameId(f"joint{k}")].translation for k in (1, 2, 3)]
    spans = {tuple(sorted((a, b))): (joints[a], joints[b]) for a, b in ((0, 1), (1, 2), (2, 0))}
    for k in edges:
        placed = vdata.oMg[k]
        axis = placed.rotation[:, 2]
        matched = [
            (a, b) for a, b in spans.values()
            if np.linalg.norm(placed.translation - (a + b) / 2) < 1e-9
        ]
        assert len(matched) == 1
        a, b = matched[0]
        assert abs(abs(axis @ (b - a)) - np.linalg.norm(b - a)) < 1e-9
        assert abs(visual.geometryObjects[k].geometry.halfLength * 2 - np.linalg.norm(b - a)) < 1e-9


def test_the_model_renders_offscreen_in_full_hd(with_friction):
    _, _, m = with_friction
    assert (m.vis.global_.offwidth, m.vis.global_.offheight) == (1920, 1080)


def test_an_unreachable_keyframe_is_refused(tmp_path):
    """`--keyframe` of a pose past the legs' stroke: exit status 1, as `export qpos` gives
    for one, the keyframe and the limit named, nothing written."""
    path = tmp_path / "m.xml"
    done = trislide("export", "mjcf", "-o", path, "--keyframe", "up=0,0,200,0,0,0", ok=(1,))
    assert "--keyframe up" in done.stderr and "unreachable" in done.stderr
    assert not path.exists()
    poses = tmp_path / "up.csv"
    write_csv(poses, POSE, [[0, 0, 200, 0, 0, 0]])
    trislide("export", "qpos", "--input", poses, ok=(1,))


def test_kinematic_only_on_a_machine_with_mass_says_it_changes_nothing(tmp_path):
    path = tmp_path / "m.xml"
    done = trislide("export", "mjcf", "--kinematic-only", "-o", path)
    assert "--kinematic-only" in done.stderr and "[mass]" in done.stderr
    assert "Kinematic only" not in path.read_text()
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.body("platform").mass[0] > 1.0


def test_keyframes_and_bad_rows(tmp_path):
    path = tmp_path / "m.xml"
    trislide("export", "mjcf", "-o", path, "--keyframe", "up=0,0,80,0,0,0", "--keyframe", "tilted=10,0,0,5,0,0")
    m = mujoco.MjModel.from_xml_path(str(path))
    assert [m.key(i).name for i in range(m.nkey)] == ["home", "up", "tilted"]
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 1)
    mujoco.mj_forward(m, d)
    assert loop_gap(m, d) < 1e-9 and abs(d.site("platform_frame").xpos[2] - 0.63) < 1e-9
    bad = trislide("export", "mjcf", "-o", path, "--keyframe", "up=0,0,x,0,0,0", ok=(2,))
    assert "--keyframe up" in bad.stderr
    poses = tmp_path / "poses.csv"
    poses.write_text("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n0,0,0,0,0,0\n0,0,nan,0,0,0\n500,0,0,0,0,0\n")
    done = trislide("export", "qpos", "--input", poses, ok=(2,))
    rows = read_csv(done.stdout)
    assert len(rows) == 3 and rows[1]["d1"] == "" and rows[2]["d1"] != ""
    assert "line 3" in done.stderr and "z_mm" in done.stderr


def test_the_done_when_from_python_alone():
    """What a Python user does: `m.to_mjcf()` into MuJoCo; after `mj_resetData` the loops are
    closed (equality violation under 1e-6 m) with the platform at home; driven from the home
    keyframe with `m.dynamics(t, poses).efforts` (friction included) along a 30 mm, 0.5 Hz
    heave for 2 s, the platform stays within 5 mm of the motion."""
    trislide_package = pytest.importorskip("trislide")
    m = trislide_package.Machine.default()
    model = mujoco.MjModel.from_xml_string(m.to_mjcf())
    d = mujoco.MjData(model)
    mujoco.mj_resetData(model, d)
    mujoco.mj_forward(model, d)
    assert loop_gap(model, d) < 1e-6
    z0 = m.describe()["home_height_mm"] / 1000
    np.testing.assert_allclose(d.site("platform_frame").xpos, [0, 0, z0], atol=1e-12)
    step = model.opt.timestep
    t = np.arange(0.0, 2.0 + step / 2, step)
    poses, rates, accelerations = heave(t)
    efforts = m.dynamics(t, poses, rates, accelerations).efforts
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    worst = 0.0
    for k in range(len(t) - 1):
        d.ctrl[:] = efforts[k]
        mujoco.mj_step(model, d)
        want = np.array([poses[k + 1, 0], poses[k + 1, 1], poses[k + 1, 2]]) / 1000 + [0, 0, z0]
        worst = max(worst, np.linalg.norm(d.site("platform_frame").xpos - want))
    assert worst < 5e-3, worst
