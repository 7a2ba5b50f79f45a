"""The layering of the packages: what may import what, checked on the source (every import
statement, at any depth) and in fresh interpreters (what a module really loads)."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
STAGES = ("seatcane_common", "sim", "semantics", "slam", "social", "navigation", "haptics")
# What each package may import of ours. The stages stand on the base layer only, but for
# social's use of the one role taxonomy (semantics.roles); the app takes every stage, and
# the studies everything.
ALLOWED = {
    "seatcane_common": set(),
    "sim": {"seatcane_common"},
    "semantics": {"seatcane_common"},
    "slam": {"seatcane_common"},
    "social": {"seatcane_common", "semantics"},
    "navigation": {"seatcane_common"},
    "haptics": {"seatcane_common"},
    "seatcane": set(STAGES),
    "experiments": {*STAGES, "seatcane"},
}
# The study commands may import the studies, inside their functions only.
STUDY_COMMANDS = REPO / "seatcane" / "cli" / "study.py"


def _imports(path: Path) -> list[tuple[str, int, bool]]:
    """(top-level package, line, at module level) of every import in a file."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    top_level = {id(node) for node in tree.body}
    guarded = set()
    for node in tree.body:   # ``if TYPE_CHECKING:`` blocks import nothing at run time
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            guarded |= {id(child) for child in ast.walk(node)}
    found = []
    for node in ast.walk(tree):
        if id(node) in guarded:
            continue
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        found += [(name.split(".")[0], node.lineno, id(node) in top_level) for name in names]
    return found


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_no_package_imports_one_above_it(package: str) -> None:
    ours = set(ALLOWED)
    wrong = []
    for path in sorted((REPO / package).rglob("*.py")):
        for imported, line, at_top in _imports(path):
            if imported not in ours or imported == package or imported in ALLOWED[package]:
                continue
            if path == STUDY_COMMANDS and imported == "experiments" and not at_top:
                continue
            wrong.append(f"{path.relative_to(REPO)}:{line} imports {imported}")
    assert not wrong, "\n".join(wrong)


def _loaded_after(code: str) -> set[str]:
    """The top-level packages loaded by ``code`` in a fresh interpreter."""
    script = code + "\nimport json, sys\nprint(json.dumps(sorted({m.split('.')[0] for m in " \
                    "sys.modules})))"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=REPO, timeout=120, check=True)
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


def test_the_session_and_the_live_sources_load_no_simulator() -> None:
    loaded = _loaded_after("import seatcane.session, seatcane.run, seatcane.sources.realsense, "
                           "seatcane.sources.recording, seatcane.sources.tum")
    assert "seatcane" in loaded and "slam" in loaded      # the imports did happen
    assert not loaded & {"sim", "experiments"}, loaded


def test_the_help_loads_no_native_library_and_no_study() -> None:
    loaded = _loaded_after(
        "from typer.testing import CliRunner\nfrom seatcane.cli import app\n"
        "for args in (['--help'], ['study', '--help'], ['slam', 'run', '--help'], "
        "['demo', '--help']):\n"
        "    assert CliRunner().invoke(app, args).exit_code == 0\n")
    assert not loaded & {"gtsam", "open3d", "ompl", "experiments", "sim", "cv2", "torch",
                         "distributed"}, loaded


def test_the_sources_registry_names_every_source() -> None:
    from seatcane.sources import SourceError, parse_spec, source_names

    assert {"sim", "realsense", "recording", "tum"} <= set(source_names())
    assert parse_spec("sim:cafe:size=4,seed=2") == ("sim", "cafe:size=4,seed=2")
    assert parse_spec("realsense") == ("realsense", None)
    with pytest.raises(SourceError, match="unknown source 'kinect'"):
        parse_spec("kinect:0")
