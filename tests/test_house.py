"""The house rules, checked in the README test command: the layers (import-linter contracts in
pyproject.toml), ruff's rule set, file sizes, and ``--help`` on every command."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 600
MAX_APP_LINES = 400


def _env(pythonpath: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(pythonpath)}


def _lint_imports(pythonpath: Path) -> subprocess.CompletedProcess:
    exe = shutil.which("lint-imports")
    if exe is None:
        pytest.fail("lint-imports is missing: pip install -e '.[test]' installs import-linter")
    return subprocess.run([exe, "--config", str(ROOT / "pyproject.toml"), "--no-cache"], cwd=pythonpath,
                          env=_env(pythonpath), capture_output=True, text=True, timeout=300)


def test_the_layers_hold():
    out = _lint_imports(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 broken" in out.stdout


@pytest.mark.parametrize(
    "module, forbidden, contract",
    [
        ("core/control/qp.py", "import core.planning.ltl", "control knows no formulas"),
        ("core/planning/abstraction.py", "import core.robots", "planning knows no kinematics"),
        ("core/scene/model.py", "import core.execution.trace", "core in layers"),
        ("core/sim/world.py", "import studio.app", "core never imports the studio"),
    ],
)
def test_a_forbidden_import_breaks_a_contract(tmp_path, module, forbidden, contract):
    """The contracts can fail: the same tree with one forbidden import added is refused."""
    for pkg in ("core", "studio", "scenes"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    path = tmp_path / module
    path.write_text(path.read_text() + f"\n{forbidden}  # a deliberately forbidden import\n")
    out = _lint_imports(tmp_path)
    assert out.returncode != 0, out.stdout
    broken = [line for line in out.stdout.splitlines() if line.endswith("BROKEN")]
    assert any(contract in line for line in broken), out.stdout


def test_ruff_passes():
    exe = shutil.which("ruff")
    if exe is None:
        pytest.fail("ruff is missing: pip install -e '.[test]' installs it")
    out = subprocess.run([exe, "check", "core", "studio", "tests", "scenes"], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr


def test_no_file_outgrows_one_idea():
    sizes = {p.relative_to(ROOT).as_posix(): len(p.read_text().splitlines())
             for folder in ("core", "studio") for p in (ROOT / folder).rglob("*.py")}
    assert sizes["studio/app.py"] <= MAX_APP_LINES, f"studio/app.py has {sizes['studio/app.py']} lines"
    big = {k: n for k, n in sizes.items() if n > MAX_LINES}
    assert not big, f"split these by idea (more than {MAX_LINES} lines): {big}"


COMMANDS = [
    ["-m", "core.plan"], ["-m", "core.run"], ["-m", "core.report"], ["-m", "core.campaign"], ["-m", "core.bench"],
    ["-m", "studio"],
    *(["-m", "core.bench", name] for name in ("planner", "constraints", "execution", "replan", "shared_execution",
                                               "campaign")),
]


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_every_command_answers_help(command):
    out = subprocess.run([sys.executable, *command, "--help"], cwd=ROOT, env=_env(ROOT), capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "usage" in out.stdout.lower()


@pytest.mark.parametrize("script", ["taskrelax-studio", "taskrelax-plan"])
def test_console_scripts_answer_help(script):
    exe = shutil.which(script) or str(Path(sys.executable).parent / script)
    if not Path(exe).exists():
        pytest.fail(f"{script} is not installed: pip install -e . installs it")
    out = subprocess.run([exe, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "usage" in out.stdout.lower(), out.stderr


def test_the_short_public_face():
    import core
    from core import load_scene, plan_task
    from core.planning.planner import plan_task as planner_plan_task

    assert plan_task is planner_plan_task
    result = plan_task(load_scene("assistive"), "F book.book")
    assert result.status == "plan" and result.plan.transfers[0].object == "book"
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        core.nope  # noqa: B018
