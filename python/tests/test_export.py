"""Model export from Python: the same bytes as `trislide export`, and its bad input."""

import warnings

import pytest

import trislide


@pytest.fixture(params=["default", "explicit"])
def machine_and_args(request, explicit_file):
    """(the machine, the `--platform` arguments that load the same machine in the command)."""
    if request.param == "default":
        return trislide.Machine.default(), []
    return trislide.Machine.from_toml(explicit_file), ["--platform", explicit_file]


def test_to_mjcf_is_the_commands_file(cli, machine_and_args, tmp_path):
    m, platform = machine_and_args
    path = tmp_path / "m.xml"
    cli(*platform, "export", "mjcf", "-o", path)
    assert m.to_mjcf() == path.read_text()
    cli(
        *platform, "export", "mjcf", "-o", path, "--keyframe", "up=0,0,20,0,0,0",
        "--keyframe", "tilted=10,-5,0,2,0,3", "--timestep", "0.001", "--no-friction",
    )
    text = m.to_mjcf(
        keyframes={"up": [0, 0, 20, 0, 0, 0], "tilted": (10, -5, 0, 2, 0, 3)},
        timestep_s=0.001,
        friction=False,
    )
    assert text == path.read_text()
    assert 'name="tilted"' in text and "frictionloss" not in text
    # Pairs keep their order as the flags do.
    assert m.to_mjcf(keyframes=[("up", [0, 0, 20, 0, 0, 0]), ("tilted", [10, -5, 0, 2, 0, 3])],
                     timestep_s=0.001, friction=False) == text


def test_to_urdf_and_loops_yaml_are_the_commands_files(cli, machine_and_args, tmp_path):
    m, platform = machine_and_args
    path = tmp_path / "m.urdf"
    cli(*platform, "export", "urdf", "-o", path)
    assert m.to_urdf() == path.read_text()
    assert m.loops_yaml() == path.with_suffix(".yaml").read_text()
    cli(*platform, "export", "urdf", "-o", path, "--no-friction")
    assert m.to_urdf(friction=False) == path.read_text()


def test_a_machine_without_mass_needs_kinematic_only(cli, tmp_path):
    g = trislide.Machine.default().describe()["geometry"]
    bare = trislide.Machine.from_geometry(
        g["platform_height_mm"], g["base_height_mm"], g["home_height_mm"], g["leg_stroke_mm"],
        g["slide_range_mm"],
    )
    assert not bare.has_dynamics
    with pytest.raises(trislide.InvalidMachine, match=r"kinematic_only=True"):
        bare.to_mjcf()
    path = tmp_path / "bare.toml"
    path.write_text(bare.to_toml())
    bare = trislide.Machine.from_toml(path)  # the origin the file names
    out = tmp_path / "bare.xml"
    cli("--platform", path, "export", "mjcf", "--kinematic-only", "-o", out)
    assert bare.to_mjcf(kinematic_only=True) == out.read_text()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bare.to_mjcf(kinematic_only=True)


def test_kinematic_only_on_a_machine_with_mass_warns_that_it_changes_nothing():
    m = trislide.Machine.default()
    with pytest.warns(UserWarning, match=r"\[mass\]"):
        text = m.to_mjcf(kinematic_only=True)
    assert text == m.to_mjcf()


@pytest.mark.parametrize(
    "arguments, message",
    [
        ({"keyframes": {"up": [0, 0, 200, 0, 0, 0]}}, r"keyframes\['up'\]: unreachable"),
        ({"keyframes": {"up": [0, 0, float("nan"), 0, 0, 0]}}, r"keyframes\['up'\].*z_mm"),
        ({"keyframes": {"home": [0] * 6}}, r"keyframes\['home'\]: needs a name other than home"),
        ({"keyframes": {"up": [0, 0, 1]}}, r"keyframes\['up'\]: expected shape \(6,\)"),
        ({"keyframes": [("up",)]}, r"keyframes: expected \(name, pose\) pairs"),
        ({"keyframes": 3}, r"keyframes: expected a dict"),
        ({"timestep_s": 0.0}, r"timestep_s: must be a positive number of seconds up to 0.01"),
        ({"timestep_s": 0.5}, r"timestep_s: must be a positive number of seconds up to 0.01"),
        ({"timestep_s": "fast"}, r"timestep_s: expected a number of seconds"),
        ({"friction": "yes"}, r"friction: expected True or False"),
    ],
)
def test_bad_export_arguments_are_named_as_python_names_them(arguments, message):
    with pytest.raises(trislide.InvalidInput, match=message) as raised:
        trislide.Machine.default().to_mjcf(**arguments)
    assert "--" not in str(raised.value)
