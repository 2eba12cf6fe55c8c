"""The source tree does not shadow the installed package."""

import pathlib
import subprocess
import sys

PACKAGE_DIR = pathlib.Path(__file__).resolve().parents[1]


def test_python_started_in_the_package_directory_imports_the_installed_package():
    """`python -c "import trislide"` in python/ (where pyproject.toml is) finds the installed
    package with its extension, not a source folder without one."""
    done = subprocess.run(
        [sys.executable, "-c", "import trislide; trislide.Machine.default(); print(trislide.__file__)"],
        cwd=PACKAGE_DIR,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert pathlib.Path(done.stdout.strip()).parent != PACKAGE_DIR / "trislide"
    assert not (PACKAGE_DIR / "trislide").exists()


def test_pytest_runs_the_suite_from_another_directory(tmp_path):
    """`python -m pytest PATH` from elsewhere collects and runs the tests (here one file)."""
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         str(PACKAGE_DIR / "tests" / "test_stubs.py")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert " passed" in done.stdout
