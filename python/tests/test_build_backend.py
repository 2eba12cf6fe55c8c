"""The build backend's progress lines: on the terminal pip runs in, past pip's capture of the
build's output, and nowhere when there is no terminal or they are turned off. And the release
profile it gives both builds: no debug information, one codegen unit a crate on few cores, a
setting the user gave kept."""

import os
import pathlib
import pty
import select
import subprocess
import sys

import pytest

BACKEND = pathlib.Path(__file__).resolve().parent.parent / "build_backend"

SCRIPT = f"""
import sys
sys.path.insert(0, {str(BACKEND)!r})
from trislide_build_progress import Progress, minutes
progress = Progress()
print("tty" if progress.tty is not None else "no tty", flush=True)
progress.say("  12 of 177 crates, " + minutes(125.4) + " (hyper)")
"""


def run_on_a_terminal(env):
    """Runs the script with a pseudo-terminal as its controlling terminal, its standard output
    a pipe (as pip captures a backend's); returns (what the pipe got, what the terminal got)."""
    pid, fd = pty.fork()
    if pid == 0:  # the child: its controlling terminal is the pty; stdout goes to a file
        out = os.open(env["OUT"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(out, 1)
        os.execve(sys.executable, [sys.executable, "-c", SCRIPT], env)
    seen = b""
    while True:
        ready, _, _ = select.select([fd], [], [], 10)
        if not ready:
            break
        try:
            chunk = os.read(fd, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        seen += chunk
    os.waitpid(pid, 0)
    os.close(fd)
    return pathlib.Path(env["OUT"]).read_text(), seen.decode()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="pseudo-terminals need fork")
def test_progress_is_written_to_the_terminal_not_to_the_captured_output(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "TRISLIDE_BUILD_PROGRESS"}
    env["OUT"] = str(tmp_path / "out")
    captured, terminal = run_on_a_terminal(env)
    assert captured.strip() == "tty"
    assert "trislide:   12 of 177 crates, 2 min 05 s (hyper) " in terminal
    assert "12 of 177" not in captured


@pytest.mark.skipif(not hasattr(os, "fork"), reason="pseudo-terminals need fork")
def test_progress_can_be_turned_off(tmp_path):
    env = dict(os.environ, TRISLIDE_BUILD_PROGRESS="0", OUT=str(tmp_path / "out"))
    captured, terminal = run_on_a_terminal(env)
    assert captured.strip() == "no tty"
    assert "trislide:" not in terminal


def test_without_a_terminal_there_is_no_progress_and_no_error():
    # A new session has no controlling terminal: /dev/tty cannot be opened (CI, a service).
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, start_new_session=True,
        stdin=subprocess.DEVNULL, env={k: v for k, v in os.environ.items()
                                       if k != "TRISLIDE_BUILD_PROGRESS"},
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "no tty"
    assert done.stderr == ""


@pytest.fixture
def backend(monkeypatch):
    """The build backend's module, imported with a stand-in for maturin (which lives only in
    pip's isolated build environment), the two profile variables unset."""
    import types

    stand_in = types.ModuleType("maturin")
    for hook in ("build_sdist", "get_requires_for_build_editable", "get_requires_for_build_sdist",
                 "get_requires_for_build_wheel"):
        setattr(stand_in, hook, lambda *args, **kwargs: None)
    monkeypatch.setitem(sys.modules, "maturin", stand_in)
    monkeypatch.syspath_prepend(str(BACKEND))
    monkeypatch.delitem(sys.modules, "trislide_build", raising=False)
    for variable in ("CARGO_PROFILE_RELEASE_DEBUG", "CARGO_PROFILE_RELEASE_CODEGEN_UNITS"):
        monkeypatch.delenv(variable, raising=False)
    import trislide_build

    return trislide_build


def test_on_few_cores_the_wheel_is_built_one_codegen_unit_a_crate(backend):
    backend._release_profile_for_the_wheel(cores=2)
    assert os.environ["CARGO_PROFILE_RELEASE_CODEGEN_UNITS"] == "1"
    assert os.environ["CARGO_PROFILE_RELEASE_DEBUG"] == "false"


def test_on_many_cores_cargo_keeps_its_codegen_units(backend):
    backend._release_profile_for_the_wheel(cores=backend.FEW_CORES + 1)
    assert "CARGO_PROFILE_RELEASE_CODEGEN_UNITS" not in os.environ
    assert os.environ["CARGO_PROFILE_RELEASE_DEBUG"] == "false"


def test_a_profile_setting_given_is_kept(backend, monkeypatch):
    monkeypatch.setenv("CARGO_PROFILE_RELEASE_CODEGEN_UNITS", "8")
    monkeypatch.setenv("CARGO_PROFILE_RELEASE_DEBUG", "line-tables-only")
    backend._release_profile_for_the_wheel(cores=2)
    assert os.environ["CARGO_PROFILE_RELEASE_CODEGEN_UNITS"] == "8"
    assert os.environ["CARGO_PROFILE_RELEASE_DEBUG"] == "line-tables-only"
