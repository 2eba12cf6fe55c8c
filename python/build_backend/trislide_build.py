"""The Python package's build backend: maturin, with the ``trislide`` command beside it.

maturin puts one Cargo target in a wheel: the extension module (``trislide._trislide``, the
crate ``trislide-python``). The command is another crate's binary (``trislide-cli``), and the
extension does not depend on it (so that it stays light). This backend builds the command
with Cargo first (release, ``--locked``, from the same workspace and with the package's
``.cargo/config.toml``, so the two builds share every common crate), puts the binary in the
wheel's ``trislide.data/scripts/`` (maturin's wheel data), which the installer copies into
the environment's ``bin/`` beside ``python``, and then lets maturin build the wheel. The
command is then the same program ``cargo install --path crates/trislide-cli`` installs.

``TRISLIDE_NO_COMMAND=1`` builds the wheel without the command (the extension alone).
Every other hook is maturin's own.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys

import maturin
from maturin import (  # noqa: F401 - the hooks pip calls, as maturin defines them
    build_sdist,
    get_requires_for_build_editable,
    get_requires_for_build_sdist,
    get_requires_for_build_wheel,
)

PACKAGE = pathlib.Path(__file__).resolve().parent.parent
WORKSPACE = PACKAGE.parent
SCRIPTS = PACKAGE / "trislide.data" / "scripts"


def _build_command() -> None:
    """Builds the ``trislide`` binary and copies it into the wheel data's scripts."""
    target = SCRIPTS / ("trislide.exe" if os.name == "nt" else "trislide")
    if target.exists():
        target.unlink()
    if os.environ.get("TRISLIDE_NO_COMMAND") == "1":
        print("trislide: TRISLIDE_NO_COMMAND=1: the wheel has no trislide command", file=sys.stderr)
        return
    manifest = WORKSPACE / "crates" / "trislide-cli" / "Cargo.toml"
    if not manifest.exists():
        raise RuntimeError(
            f"the trislide command's crate is not at {manifest}: build from the repository "
            "(pip install ./python), or set TRISLIDE_NO_COMMAND=1 for the extension alone"
        )
    cargo = os.environ.get("CARGO", "cargo")
    command = [
        cargo, "build", "--release", "--locked", "-p", "trislide-cli", "--bin", "trislide",
        "--manifest-path", str(WORKSPACE / "Cargo.toml"), "--message-format=json-render-diagnostics",
    ]
    print("trislide: building the trislide command: " + " ".join(command), file=sys.stderr)
    done = subprocess.run(command, cwd=PACKAGE, stdout=subprocess.PIPE, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"cargo could not build the trislide command (exit {done.returncode})")
    executable = None
    for line in done.stdout.splitlines():
        try:
            message = json.loads(line)
        except ValueError:
            continue
        if message.get("reason") == "compiler-artifact" and message.get("executable"):
            if message.get("target", {}).get("name") == "trislide":
                executable = message["executable"]
    if executable is None:
        raise RuntimeError("cargo built no trislide executable")
    SCRIPTS.mkdir(parents=True, exist_ok=True)
    shutil.copy2(executable, target)


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    # maturin reads the wheel data directory's layout already here: it must exist.
    SCRIPTS.mkdir(parents=True, exist_ok=True)
    return maturin.prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def prepare_metadata_for_build_editable(metadata_directory, config_settings=None):
    SCRIPTS.mkdir(parents=True, exist_ok=True)
    return maturin.prepare_metadata_for_build_editable(metadata_directory, config_settings)


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    _build_command()
    return maturin.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    _build_command()
    return maturin.build_editable(wheel_directory, config_settings, metadata_directory)
