"""Arguments as Python names them, and arrays of an ambiguous shape taken as documented."""

import numpy as np
import pytest

import trislide


def test_a_six_by_six_array_is_six_poses_in_rows():
    """(6, 6) is six rows: the same answers as each row alone, whatever the transpose
    would have given."""
    m = trislide.Machine.default()
    poses = np.array([
        [10, 0, 20, 0, 5, 0], [0, -15, 0, 3, 0, 0], [5, 5, 5, 1, 1, 1],
        [-20, 10, -10, 0, -4, 6], [0, 0, 30, 0, 0, 0], [30, 0, 0, 0, 0, -8],
    ], dtype=float)
    batch = m.ik(poses)
    assert batch.joints.shape == (6, 6)
    for k in range(6):
        np.testing.assert_allclose(batch.joints[k], m.ik(poses[k]).joints, atol=1e-9)
    assert not np.allclose(m.ik(poses.T).joints, batch.joints)
    t = np.linspace(0.0, 0.5, 6)
    d = m.dynamics(t, poses * 0.1)
    assert d.efforts.shape == (6, 6)
    assert "(6, 6)" in trislide.Machine.__doc__ and "rows" in trislide.Machine.__doc__
    assert "(6, 6) array is six poses" in trislide.__doc__


def test_values_in_columns_are_refused_with_the_transpose_named():
    m = trislide.Machine.default()
    with pytest.raises(trislide.InvalidInput, match=r"poses: expected shape \(6,\) or \(N, 6\).*got \(6, 4\).*transpose, shape \(4, 6\)"):
        m.ik(np.zeros((6, 4)))


def test_errors_name_the_python_arguments_not_the_commands_flags():
    with pytest.raises(trislide.InvalidInput, match=r"^name: 'brakeing' is not one of braking") as raised:
        trislide.vehicle_scenario("brakeing")
    assert "--" not in str(raised.value)
    m = trislide.Machine.default()
    vehicle = trislide.vehicle_scenario("braking")[:50]
    with pytest.raises(trislide.InvalidInput, match=r"^rate_hz: must be a positive number of Hz") as raised:
        m.cue(vehicle, rate_hz=0.0)
    assert "--" not in str(raised.value)
    with pytest.raises(trislide.InvalidInput, match=r"^rate_hz:") as raised:
        m.cue(vehicle, rate_hz=50_000.0)
    assert "--" not in str(raised.value)
