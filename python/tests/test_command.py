"""The `trislide` command the wheel installs beside the package (the build backend puts the
binary in the wheel's scripts): present in the environment's bin/, and the same program as
the workspace's build."""

import json
import os
import pathlib
import subprocess
import sys

import pytest

import trislide

BIN = pathlib.Path(sys.executable).parent
INSTALLED = BIN / ("trislide.exe" if os.name == "nt" else "trislide")


def installed_command():
    if not INSTALLED.exists():
        if os.environ.get("TRISLIDE_EXPECT_COMMAND") == "1":
            pytest.fail(f"no trislide command in {BIN}")
        pytest.skip(f"no trislide command in {BIN} (an editable or TRISLIDE_NO_COMMAND=1 build)")
    return str(INSTALLED)


def test_the_installed_command_runs_and_describes_the_packages_machine():
    done = subprocess.run([installed_command(), "describe", "--json"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == trislide.Machine.default().describe()


def test_the_installed_command_exports_what_the_package_exports(tmp_path):
    path = tmp_path / "m.xml"
    done = subprocess.run(
        [installed_command(), "export", "mjcf", "-o", str(path), "--keyframe", "up=0,0,20,0,0,0"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert path.read_text() == trislide.Machine.default().to_mjcf(keyframes={"up": [0, 0, 20, 0, 0, 0]})
    # Its whole interface: every subcommand is there (the web server and the real-time loop).
    help_text = subprocess.run([installed_command(), "--help"], capture_output=True, text=True).stdout
    for command in ("ik", "fk", "dynamics", "simulate", "cue", "drive", "serve", "export"):
        assert f"  {command}" in help_text, command
