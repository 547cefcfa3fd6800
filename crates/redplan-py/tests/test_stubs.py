"""The stubs match the native module (mypy's stubtest), and name the planners as the core does."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from typing import get_args

import pytest

import redplan
from redplan.types import PlannerName

PACKAGE = Path(redplan.__file__).resolve().parent


def test_stubtest() -> None:
    pytest.importorskip("mypy")
    result = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "redplan._redplan"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_package_type_checks() -> None:
    """The pure-Python modules agree with the stubs (mypy on the installed package)."""
    pytest.importorskip("mypy")
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "-p", "redplan"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_planner_literal_is_the_core_list() -> None:
    # PLANNERS comes from the core's list; the Literal type checkers see must name the same.
    assert list(get_args(PlannerName)) == redplan.PLANNERS


def test_no_module_spells_its_own_planner_literal() -> None:
    """Every planner parameter is typed with `PlannerName`, so the list above is the only one."""
    planner_literal = re.compile(r'Literal\[[^\]]*"(paper|global|pinv|fixed)"')
    spelled = [
        path.name
        for path in sorted([*PACKAGE.glob("*.py"), *PACKAGE.glob("*.pyi")])
        if path.name != "types.py" and planner_literal.search(path.read_text())
    ]
    assert not spelled, spelled
    assert planner_literal.search((PACKAGE / "types.py").read_text())
