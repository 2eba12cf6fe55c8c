"""Shared fixtures: the `trislide` command (for the same numbers from both front ends) and a
hand-made `[explicit]` machine."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

# An [explicit] machine with unequal, tilted slideways and an off-centre platform triangle.
EXPLICIT_TOML = """
name = "uneven"
description = "Hand-made: three unequal slideways, none parallel, starts off the ground plane"

[explicit]
slideway_starts_mm = [[351.123456789, -135.5, 3.25], [-291.913, -235.609, -1.5], [-58.087, 370.609, 0.1]]
slideway_ends_mm   = [[349.9, 141.7, 3.25], [-50.3, -372.25, 2.0], [-299.1, 233.3, 0.1]]
platform_joints_mm = [[201.5, 0.3, 0.0], [-100.7, -173.205, 1.1], [-99.1, 170.0, -0.7]]
home_height_mm = 551.3
leg_stroke_mm = 330.7

[limits]
spherical_joint_cone_deg = 37.3
leg_tilt_range_deg = [-47.1, 33.3]
leg_clearance_mm = 41.7

[mass]
platform_kg = 181.3
platform_com_mm = [1.1, -2.3, 121.7]
platform_inertia_kgm2 = [14.1, 15.2, 20.3, 0.11, -0.07, 0.013]
carriage_kg = 15.1
housing_kg = 9.3
housing_com_mm = 180.7
housing_inertia_kgm2 = [0.021, 0.153]
rod_kg = 3.3
rod_com_mm = 250.1
rod_inertia_kgm2 = [0.0031, 0.061]

[friction]
slide_viscous_N_s_per_m = 61.3
leg_coulomb_N = 40.7
"""


def _find_cli():
    given = os.environ.get("TRISLIDE_BIN")
    if given:
        if not os.access(given, os.X_OK):
            raise RuntimeError(f"TRISLIDE_BIN={given} is not an executable")
        return given
    # The most recently built of the workspace's binaries, else the one on PATH.
    built = [ROOT / "target" / profile / "trislide" for profile in ("release", "debug")]
    built = [b for b in built if b.exists()]
    if built:
        return str(max(built, key=lambda b: b.stat().st_mtime))
    return shutil.which("trislide")


@pytest.fixture(scope="session")
def cli():
    """Runs the `trislide` command and returns its standard output (status 0 or 1)."""
    binary = _find_cli()
    if binary is None:
        pytest.skip("no trislide binary: build it (cargo build) or set TRISLIDE_BIN")

    def run(*args, check_status=(0, 1)):
        done = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
        if done.returncode not in check_status:
            raise AssertionError(f"trislide {' '.join(map(str, args))}: {done.stderr}")
        return done.stdout

    return run


@pytest.fixture(scope="session")
def explicit_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("machines") / "uneven.toml"
    path.write_text(EXPLICIT_TOML)
    return path
