"""The layout is the architecture: import rules between packages, checked on the source."""

import ast
import pathlib

import pytest

pytestmark = pytest.mark.timeout(120)

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _imports(path):
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def _sources(package):
    return sorted((ROOT / package).rglob("*.py"))


def _violations(package, forbidden, allowed_files=()):
    found = []
    for path in _sources(package):
        rel = path.relative_to(ROOT).as_posix()
        if rel in allowed_files:
            continue
        for name in _imports(path):
            if name.split(".")[0] in forbidden:
                found.append(f"{rel} imports {name}")
    return found


def test_sim_imports_nothing_of_the_project_nor_mavlink():
    assert _violations("sim", {"autopilot", "gcs", "pymavlink", "control"}) == []


def test_mavproto_stands_on_pymavlink_alone():
    assert _violations("mavproto", {"sim", "autopilot", "gcs", "control"}) == []


def test_autopilot_meets_sim_only_in_the_runner():
    allowed = {"autopilot/runner.py"}
    assert _violations("autopilot", {"sim"}, allowed) == []
    assert _violations("autopilot", {"gcs"}) == []


def test_autopilot_flight_code_does_not_speak_mavlink():
    found = [v for v in _violations("autopilot", {"pymavlink"})
             if not v.startswith("autopilot/mavlink/")]
    assert found == []


def test_gcs_never_imports_the_autopilot():
    assert _violations("gcs", {"autopilot"}) == []


@pytest.mark.parametrize("package", ["sim", "mavproto", "autopilot", "gcs"])
def test_every_module_declares_all(package):
    missing = []
    for path in _sources(package):
        tree = ast.parse(path.read_text())
        names = {t.id for node in tree.body if isinstance(node, (ast.Assign, ast.AnnAssign))
                 for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
                 if isinstance(t, ast.Name)}
        if "__all__" not in names and path.name != "__main__.py":
            missing.append(path.relative_to(ROOT).as_posix())
    assert missing == []
