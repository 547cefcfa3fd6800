"""The example script runs and writes its figures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO_ROOT

pytest.importorskip("matplotlib")


def test_plan_default_example(tmp_path: Path) -> None:
    script = REPO_ROOT / "examples" / "plan_default.py"
    result = subprocess.run(
        [sys.executable, str(script), "--quick", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    for planner in ("paper", "pinv", "fixed"):
        assert planner in result.stdout
    assert "fastest:" in result.stdout
    assert "rapier2d replay of" in result.stdout and ": ok" in result.stdout
    assert len(list(tmp_path.glob("*.png"))) >= 7
    assert (tmp_path / "fig11_engine_torques.png").is_file()
