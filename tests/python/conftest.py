"""Shared fixtures of the fbrl Python tests.

CTest runs them with PYTHONPATH pointing at the build tree's package and FBRL_EXE at the fbrl
binary of the same build (tests/python/CMakeLists.txt), so the Python results are compared with
the command line of the same build.
"""

import os
import pathlib
import shutil
import subprocess

import pytest

HERE = pathlib.Path(__file__).resolve().parent
SOURCE = HERE.parent.parent


@pytest.fixture(scope="session")
def fbrl_exe():
    exe = os.environ.get("FBRL_EXE") or shutil.which("fbrl")
    if not exe:
        pytest.skip("FBRL_EXE is not set (run through ctest)")
    return exe


@pytest.fixture(scope="session")
def source_dir():
    """The repository's top folder."""
    return SOURCE


@pytest.fixture(scope="session")
def asia_path():
    return str(SOURCE / "tests" / "bn" / "data" / "asia.bif")


@pytest.fixture
def cli(fbrl_exe):
    """Runs the fbrl binary; returns the CompletedProcess (text)."""

    def run(*args, check=True):
        p = subprocess.run([fbrl_exe, *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"fbrl {' '.join(map(str, args))} failed: {p.stderr}")
        return p

    return run
