"""The installed console scripts (``pyproject.toml [project.scripts]``) start and answer.

The system tests start ``python -m autopilot.cli``; this checks the entry points users
type, as ``pip install`` wrote them next to the interpreter.
"""

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.timeout(60)

BIN = Path(sys.executable).parent


@pytest.mark.parametrize("script, expected", [
    ("autopilot", "--frame"),
    ("gcs", "mission"),
])
def test_console_script_prints_its_help(script, expected):
    path = BIN / script
    assert path.exists(), f"{path} not installed: run `make test` (pip install -e .)"
    done = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=50)
    assert done.returncode == 0, done.stderr
    assert expected in done.stdout


def test_bad_arguments_give_one_line_and_exit_two():
    done = subprocess.run([str(BIN / "autopilot"), "--frame", "submarine"], capture_output=True,
                          text=True, timeout=50)
    assert done.returncode == 2
    assert "submarine" in done.stderr and "Traceback" not in done.stderr
