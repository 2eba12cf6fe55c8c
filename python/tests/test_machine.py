"""Making machines, writing them back, pickling, and every kind of bad input."""

import multiprocessing
import pickle

import numpy as np
import pytest

import trislide
from conftest import EXPLICIT_TOML, ROOT


def test_the_default_is_the_paper_optimum():
    m = trislide.Machine.default()
    assert m.name == "paper-optimum"
    assert m == trislide.Machine.builtin("paper-optimum")
    assert m == trislide.Machine.from_toml(ROOT / "platforms" / "paper-optimum.toml")
    assert "paper-optimum" in repr(m) and "Machine" in repr(m)
    assert set(trislide.BUILT_IN) == {"paper-optimum", "paper-round3"}
    # SPEC.md: at home every carriage is mid-travel and every leg sqrt(150² + 550²) mm long.
    np.testing.assert_allclose(m.home_joints, [135] * 3 + [np.hypot(150, 550)] * 3, atol=1e-9)


def test_from_geometry_is_the_description_of_the_same_parameters():
    m = trislide.Machine.from_geometry(
        platform_height_mm=300, base_height_mm=1050, home_height_mm=550, leg_stroke_mm=330, slide_range_mm=270
    )
    poses = np.random.default_rng(1).uniform(-60, 60, (100, 6))
    np.testing.assert_array_equal(m.ik(poses).joints, trislide.Machine.default().ik(poses).joints)
    assert not m.has_dynamics
    g = trislide.Machine.from_geometry(350, 1000, 500, 300, 250, leg_min_length_mm=380, name="mine")
    assert g.name == "mine" and g.describe()["leg_length_mm"]["min"] == pytest.approx(380)
    assert g.describe()["geometry"]["platform_height_mm"] == 350


def test_to_toml_reads_back_to_the_same_machine():
    for m in [trislide.Machine.default(), trislide.Machine.builtin("paper-round3"), trislide.Machine.from_toml_str(EXPLICIT_TOML)]:
        again = trislide.Machine.from_toml_str(m.to_toml())
        assert again == m and again.describe() == m.describe()
        assert "[mass]" in again.to_toml() or not m.has_dynamics


def _far_ik(m):
    return m.ik(np.full((1000, 6), 5.0)).joints


def test_machines_pickle_and_work_in_worker_processes():
    m = trislide.Machine.from_toml_str(EXPLICIT_TOML, "uneven.toml")
    again = pickle.loads(pickle.dumps(m))
    assert again == m and again.name == "uneven" and again.origin == "uneven.toml"
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        results = pool.map(_far_ik, [m, trislide.Machine.default()])
    np.testing.assert_array_equal(results[0], _far_ik(m))
    np.testing.assert_array_equal(results[1], _far_ik(trislide.Machine.default()))


def test_machine_cannot_be_made_by_its_constructor():
    with pytest.raises(TypeError, match="Machine.default"):
        trislide.Machine()


@pytest.mark.parametrize(
    "poses, message",
    [
        ([1, 2, 3], r"shape \(6,\) or \(N, 6\)"),
        (np.zeros((4, 5)), r"\(4, 5\)"),
        (np.zeros((2, 3, 6)), r"\(2, 3, 6\)"),
        ([[0, 0, 0, 0, 0, 0], [0, 0, np.nan, 0, 0, 0]], r"poses row 1: z_mm is NaN"),
        ([0, 0, 0, 0, np.inf, 0], r"^pose: pitch_deg is inf"),
        ([[0, 0, 0, 0, np.inf, 0]], r"^poses row 0: pitch_deg is inf"),
        (["a", 0, 0, 0, 0, 0], r"real numbers"),
        ("000000", r"string"),
        ([[0, 0, 0], [0, 0, 0, 0, 0, 0]], r"not an array of numbers|real numbers|shape"),
        ([1 + 2j] * 6, r"real numbers"),
        (None, r"real numbers|shape"),
    ],
)
def test_bad_poses_raise_invalid_input(poses, message):
    with pytest.raises(trislide.InvalidInput, match=message):
        trislide.Machine.default().ik(poses)


def test_the_errors_are_value_errors():
    assert issubclass(trislide.InvalidInput, ValueError)
    assert issubclass(trislide.InvalidMachine, ValueError)


def test_bad_joints_and_guesses_raise():
    m = trislide.Machine.default()
    with pytest.raises(trislide.InvalidInput, match="joints row 2: l1_mm"):
        m.fk([[135, 135, 135, 570, 570, 570]] * 2 + [[135, 135, 135, np.nan, 570, 570]])
    with pytest.raises(trislide.InvalidInput, match="guess"):
        m.fk([135, 135, 135, 570, 570, 570], guess=[0, 0, 0])
    with pytest.raises(trislide.InvalidInput, match="max_iterations"):
        m.fk([135, 135, 135, 570, 570, 570], max_iterations=0)
    with pytest.raises(trislide.InvalidInput, match="joints"):
        m.fk_all([[135, 135, 135, 570, 570]] * 2)
    with pytest.raises(trislide.InvalidInput, match="joints row 1: d3_mm"):
        m.fk_all([[135, 135, 135, 570, 570, 570], [135, 135, np.inf, 570, 570, 570]])
    with pytest.raises(trislide.InvalidInput, match="outputs: 'joint' is not an output"):
        m.ik([0, 0, 0, 0, 0, 0], outputs=("joint", "reachable"))
    with pytest.raises(trislide.InvalidInput, match="pose"):
        m.jacobian([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(trislide.InvalidInput, match="resolution_mm"):
        m.workspace_volume(0.1)


def test_a_joint_vector_without_assembly_is_not_an_error():
    m = trislide.Machine.default()
    fk = m.fk([0, 0, 0, 10, 10, 10])
    assert fk.converged is False and np.isnan(fk.poses).all() and fk.violations.startswith("error:")
    modes = m.fk_all([0, 0, 0, 10, 10, 10])
    assert len(modes) == 0 and modes.poses.shape == (0, 6) and modes.odd_count_reason


def test_bad_descriptions_raise_invalid_machine(tmp_path):
    with pytest.raises(trislide.InvalidMachine, match="no-such.toml"):
        trislide.Machine.from_toml(tmp_path / "no-such.toml")
    with pytest.raises(trislide.InvalidMachine, match="not-a-machine"):
        trislide.Machine.builtin("not-a-machine")
    bad = EXPLICIT_TOML.replace("home_height_mm = 551.3", "home_height_mm = 'high'")
    with pytest.raises(trislide.InvalidMachine, match="home_height_mm"):
        trislide.Machine.from_toml_str(bad, "bad.toml")
    with pytest.raises(trislide.InvalidMachine, match="bad.toml"):
        trislide.Machine.from_toml_str("[geometry]\nplatform_height_mm = 300\nnonsense = 1\n", "bad.toml")
    path = tmp_path / "broken.toml"
    path.write_text("[geometry\n")
    with pytest.raises(trislide.InvalidMachine, match="broken.toml"):
        trislide.Machine.from_toml(path)
    with pytest.raises(trislide.InvalidMachine, match="platform_height_mm"):
        trislide.Machine.from_geometry(np.nan, 1050, 550, 330, 270)
    with pytest.raises(trislide.InvalidMachine, match="base_height_mm"):
        trislide.Machine.from_geometry(300, "wide", 550, 330, 270)
    with pytest.raises(trislide.InvalidMachine):
        trislide.Machine.from_geometry(300, 1050, -550, 330, 270)


def test_dynamics_needs_a_mass_table():
    m = trislide.Machine.from_geometry(300, 1050, 550, 330, 270)
    with pytest.raises(trislide.InvalidMachine, match=r"\[mass\]"):
        m.dynamics(np.arange(3) * 0.01, np.zeros((3, 6)))
