"""The Python package's build backend: maturin, with the ``trislide`` command beside it.

maturin puts one Cargo target in a wheel: the extension module (``trislide._trislide``, the
crate ``trislide-python``). The command is another crate's binary (``trislide-cli``), and the
extension does not depend on it (so that it stays light). This backend builds the command
with Cargo first (release, ``--locked``, from the same workspace and with the package's
``.cargo/config.toml``, the same profile and, by the two manifests, the same features of
every crate they share, so that the extension's build compiles only its own crates), puts the
binary in the
wheel's ``trislide.data/scripts/`` (maturin's wheel data), which the installer copies into
the environment's ``bin/`` beside ``python``, and then lets maturin build the wheel. The
command is then the same program ``cargo install --path crates/trislide-cli`` installs.

``TRISLIDE_NO_COMMAND=1`` builds the wheel without the command (the extension alone).
Every other hook is maturin's own.

pip shows a build backend's output only with ``pip install -v``; without it a source install
would sit silent for minutes. So the backend also writes a few lines of progress straight to
the terminal pip runs in (``/dev/tty``, where there is one): when each build starts, every
ten seconds the command's crates compiled so far against its dependency tree's count, and
each build's time. ``TRISLIDE_BUILD_PROGRESS=0`` turns them off; without a terminal (CI, a
pipe) there are none. Cargo's and maturin's own output goes to pip as before.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys
import time

import maturin
from trislide_build_progress import PROGRESS_EVERY_S, Progress, minutes
from maturin import (  # noqa: F401 - the hooks pip calls, as maturin defines them
    build_sdist,
    get_requires_for_build_editable,
    get_requires_for_build_sdist,
    get_requires_for_build_wheel,
)

PACKAGE = pathlib.Path(__file__).resolve().parent.parent
WORKSPACE = PACKAGE.parent
SCRIPTS = PACKAGE / "trislide.data" / "scripts"
def _crates_in_tree(cargo: str) -> int | None:
    """How many crates the command's build compiles at most (its dependency tree's count)."""
    done = subprocess.run(
        [cargo, "tree", "--locked", "-q", "-p", "trislide-cli", "-e", "normal,build",
         "--prefix", "none", "-f", "{p}", "--manifest-path", str(WORKSPACE / "Cargo.toml")],
        cwd=PACKAGE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )
    if done.returncode != 0:
        return None
    return len({line.split(" (")[0] for line in done.stdout.splitlines() if line.strip()})


def _cores() -> int:
    """The processors this build may run on (its affinity, where the system says)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


FEW_CORES = 4
"""At most this many processors, the wheel's crates are each compiled as one codegen unit."""


def _release_profile_for_the_wheel(cores: int | None = None) -> None:
    """The release profile the wheel's two builds use, by Cargo's environment variables (both
    builds see the same, so they still share their crates; a ``CARGO_PROFILE_RELEASE_*`` given
    is kept):

    - without the workspace's line tables (kept there for profiling): the command 11 MB
      instead of 55, the extension 4 MB instead of 26, in the same time;
    - on a machine of at most ``FEW_CORES`` processors, one codegen unit a crate instead of
      Cargo's 16: the 16 parts of a crate are optimised apart and then again together
      (ThinLTO), about twice the work of one, which pays only where there are cores to run the
      parts side by side. On two cores the command's build takes some 95 s instead of 122, and
      the code is at least as fast (one unit inlines across the whole crate).

    ``cores``: the processors to decide for (by default this machine's)."""
    os.environ.setdefault("CARGO_PROFILE_RELEASE_DEBUG", "false")
    if (cores if cores is not None else _cores()) <= FEW_CORES:
        os.environ.setdefault("CARGO_PROFILE_RELEASE_CODEGEN_UNITS", "1")


def _build_command() -> bool:
    """Builds the ``trislide`` binary and copies it into the wheel data's scripts; says whether
    it did (not with ``TRISLIDE_NO_COMMAND=1``)."""
    target = SCRIPTS / ("trislide.exe" if os.name == "nt" else "trislide")
    if target.exists():
        target.unlink()
    if os.environ.get("TRISLIDE_NO_COMMAND") == "1":
        print("trislide: TRISLIDE_NO_COMMAND=1: the wheel has no trislide command", file=sys.stderr)
        return False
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
    progress = Progress()
    total = _crates_in_tree(cargo) if progress.tty is not None else None
    of_total = f" of {total}" if total else ""
    progress.say(f"building the trislide command (cargo build --release, {total or 'its'} crates; "
                 "`pip install -v` shows Cargo's own output)")
    start = last = time.monotonic()
    compiled: set[str] = set()  # the packages whose library or binary is built
    executable = None
    with subprocess.Popen(command, cwd=PACKAGE, stdout=subprocess.PIPE, text=True) as cargo_run:
        for line in cargo_run.stdout or ():
            try:
                message = json.loads(line)
            except ValueError:
                continue
            if message.get("reason") != "compiler-artifact":
                continue
            if "custom-build" not in message.get("target", {}).get("kind", ()):
                compiled.add(message.get("package_id", ""))
            if message.get("executable") and message.get("target", {}).get("name") == "trislide":
                executable = message["executable"]
            now = time.monotonic()
            if now - last >= PROGRESS_EVERY_S:
                last = now
                crate = message.get("target", {}).get("name", "?")
                progress.say(f"  {len(compiled)}{of_total} crates, {minutes(now - start)} ({crate})")
    if cargo_run.returncode != 0:
        progress.say("cargo could not build the trislide command: `pip install -v` shows why")
        raise RuntimeError(f"cargo could not build the trislide command (exit {cargo_run.returncode})")
    progress.say(f"the trislide command built in {minutes(time.monotonic() - start)}")
    if executable is None:
        raise RuntimeError("cargo built no trislide executable")
    SCRIPTS.mkdir(parents=True, exist_ok=True)
    shutil.copy2(executable, target)
    return True


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    # maturin reads the wheel data directory's layout already here: it must exist.
    SCRIPTS.mkdir(parents=True, exist_ok=True)
    return maturin.prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def prepare_metadata_for_build_editable(metadata_directory, config_settings=None):
    SCRIPTS.mkdir(parents=True, exist_ok=True)
    return maturin.prepare_metadata_for_build_editable(metadata_directory, config_settings)


def _with_progress(build, with_command: bool):
    """Runs one of maturin's builds, its start and time said on the terminal."""
    progress = Progress()
    what = ("pyo3, numpy and the module: the crates it shares with the command are built"
            if with_command else "the library, pyo3, numpy and the module")
    progress.say(f"building the extension with maturin ({what})")
    start = time.monotonic()
    result = build()
    progress.say(f"the extension built in {minutes(time.monotonic() - start)}\n")
    return result


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    _release_profile_for_the_wheel()
    with_command = _build_command()
    return _with_progress(
        lambda: maturin.build_wheel(wheel_directory, config_settings, metadata_directory),
        with_command)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    _release_profile_for_the_wheel()
    with_command = _build_command()
    return _with_progress(
        lambda: maturin.build_editable(wheel_directory, config_settings, metadata_directory),
        with_command)
