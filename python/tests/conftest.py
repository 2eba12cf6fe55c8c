"""Shared fixtures: the `trislide` command (for the same numbers from both front ends) and a
hand-made `[explicit]` machine."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

# An [explicit] machine with unequal, tilted slideways and an off-centre platform triangle.
# An [explicit] machine with unequal, tilted slideways, every limit, a full inertia and
# friction: nothing may rely on the symmetric layout.
EXPLICIT_TOML = (ROOT / "tests" / "fixtures" / "uneven.toml").read_text()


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
